"""The energy's fast paths compute what the plain MLP over concat(state, action) computes: the split
first layer in both searches and in the training loss, checkpoints of the concatenated layout, and
the bfloat16 evaluation of the search, within its stated tolerance of float32."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import OBS_STATE
from safetensors.torch import load_file
from torch import nn

from lerobot_xekbc.ebm import (
    EnergyMLP,
    QuadraticEnergy,
    SamplerConfig,
    importance_sampling,
    info_nce_loss,
    search_plan,
    softmax_resampling,
    uniform_counter_examples,
)
from lerobot_xekbc.ebm.search_plan import HiddenWorkspace, fused_linear
from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy
from lerobot_xekbc.policy.action_search import search
from lerobot_xekbc.policy.processor_steps import MEAN_STEP, OBS_SCALED_STATE, OBS_VELOCITY

FIXTURES = Path(__file__).parent / "fixtures" / "xekbc_ibc_v0"
STATE, ACTION = 10, 5  # the public IBC reference's observation and action sizes
# bfloat16's stated tolerance, in units of the energy's spread over the box (the mean over states
# of the standard deviation of E(s, .) over uniform actions): how much higher the float32 energy
# of the bfloat16 search's pick may be than that of the float32 search's pick, for every state
# and for the median state. The median distance between the two picks is bounded by the float32
# search's own: that between its picks under two sampling seeds.
BF16_WORST_GAP, BF16_MEDIAN_GAP = 0.1, 0.01


class ConcatenatedEnergy(nn.Module):
    """The MLP over concat(state, action) evaluated as written: the state copied to every candidate."""

    def __init__(self, energy: EnergyMLP) -> None:
        super().__init__()
        self.energy = energy

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        expanded = state.unsqueeze(1).expand(-1, actions.shape[1], -1)
        return self.energy.net(torch.cat((expanded, actions), dim=-1)).squeeze(-1)


def _inputs(batch: int, count: int, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(batch)
    state = torch.randn((batch, STATE), generator=generator, dtype=dtype)
    return state, 2 * torch.rand((batch, count, ACTION), generator=generator, dtype=dtype) - 1


@pytest.mark.parametrize("batch", [1, 3])
def test_the_split_first_layer_gives_the_energies_and_gradients_of_the_concatenated_mlp(batch: int) -> None:
    torch.manual_seed(0)
    energy = EnergyMLP(STATE, ACTION).double()
    state, actions = _inputs(batch, 129, torch.float64)
    split = energy.action_energies(energy.state_part(state), actions)
    plain = ConcatenatedEnergy(energy)(state, actions)
    assert split.shape == (batch, 129)
    assert torch.allclose(split, plain, rtol=0, atol=1e-12)
    with torch.no_grad():  # what the searches call
        assert torch.allclose(energy(state, actions), plain, rtol=0, atol=1e-12)
    # The training loss and its gradients (InfoNCE, the first candidate the positive), through the
    # split, through the training forward and through the concatenated MLP.
    gradients = []
    for scores in (split, energy(state, actions), plain):
        energy.zero_grad()
        info_nce_loss(scores[:, 0], scores[:, 1:]).backward()
        gradients.append([p.grad.clone() for p in energy.parameters()])
    for ours, training, theirs in zip(*gradients, strict=True):
        assert torch.allclose(ours, theirs, rtol=1e-10, atol=1e-12)
        assert torch.allclose(training, theirs, rtol=1e-10, atol=1e-12)
    # float32 agrees with float64 as closely as the concatenated float32 MLP does.
    single = EnergyMLP(STATE, ACTION)
    single.load_state_dict({k: v.float() for k, v in energy.state_dict().items()})
    with torch.no_grad():
        ours32 = single(state.float(), actions.float()).double()
        theirs32 = ConcatenatedEnergy(single)(state.float(), actions.float()).double()
    assert (ours32 - plain).abs().max() <= 4 * (theirs32 - plain).abs().max() + 1e-6


@pytest.mark.parametrize("method", [importance_sampling, softmax_resampling])
@pytest.mark.parametrize("energy_form", ["mlp", "quadratic"])
def test_both_searches_choose_the_actions_of_the_energy_evaluated_whole(method, energy_form: str) -> None:  # noqa: ANN001
    """With the state's share computed once per search, the same candidates, energies and picks as
    calling the energy on (state, candidates) every round, seed for seed."""
    torch.manual_seed(0)
    if energy_form == "mlp":
        energy = EnergyMLP(STATE, ACTION).double()
        whole = ConcatenatedEnergy(energy)
    else:
        energy = QuadraticEnergy(STATE, ACTION, log_precision=0.0).double()

        class Whole(nn.Module):  # no state_part: the search calls forward every round
            def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
                return energy(state, actions)

        whole = Whole()
    state, candidates = _inputs(4, 256, torch.float64)
    low, high = -torch.ones(ACTION, dtype=torch.float64), torch.ones(ACTION, dtype=torch.float64)
    picks = [
        method(e, state, candidates, low, high, SamplerConfig(), torch.Generator().manual_seed(7))
        for e in (energy, whole)
    ]
    assert picks[0].shape == (4, ACTION)
    assert torch.equal(picks[0], picks[1])
    assert picks[0].abs().max() <= 1.0
    # The caller's candidates are left as they were.
    assert torch.equal(candidates, _inputs(4, 256, torch.float64)[1])


def test_the_search_keeps_its_layer_buffers_between_calls_and_its_16_bit_weights_follow_the_model() -> None:
    """Without gradients the hidden layers write into buffers kept from call to call: the energies
    are those of the allocating path, the returned energies are the caller's own, and the bfloat16
    copies of the weights are renewed when training or loading changes the weights."""
    torch.manual_seed(0)
    energy = EnergyMLP(STATE, ACTION)
    state, actions = _inputs(1, 256, torch.float32)
    with torch.no_grad():
        first = energy(state, actions)
        kept = [
            buffer.data_ptr() for buffer in energy._workspace.buffers(256, 256, first.dtype, first.device)
        ]
        second = energy(state, actions.flip(1))
        assert [
            buffer.data_ptr() for buffer in energy._workspace.buffers(256, 256, first.dtype, first.device)
        ] == kept
    assert torch.equal(second, first.flip(1))  # the first call's result was not overwritten
    with torch.enable_grad():  # the training path allocates as it goes
        assert torch.allclose(first, energy(state, actions), rtol=0, atol=1e-5)

    def bf16_energies() -> torch.Tensor:
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
            return energy(state, actions).float()

    def float32_energies() -> torch.Tensor:
        with torch.no_grad():
            return energy(state, actions)

    before = bf16_energies()
    # An optimiser's step changes the weights in place, loading replaces their values: either way
    # the bfloat16 energies are those of the new weights, within bfloat16's rounding of them (a small
    # share of how far the energies moved), and not those of the cast kept from before.
    for change in ("step", "load"):
        with torch.no_grad():
            if change == "step":
                for parameter in energy.parameters():
                    parameter.add_(0.05 * torch.randn_like(parameter))
            else:
                energy.load_state_dict(EnergyMLP(STATE, ACTION).state_dict())
        now, reference = bf16_energies(), float32_energies()
        moved = (reference - before).abs().max()
        assert moved > 0
        assert (now - reference).abs().max() <= 0.05 * moved, change
        before = now


def test_float32_and_bfloat16_searches_in_turn_keep_their_own_buffers() -> None:
    """A policy evaluated in float32 and bfloat16 alternately (as the speed comparison does) keeps
    one pair of buffers per dtype instead of renewing them at every change of dtype."""
    torch.manual_seed(0)
    energy = EnergyMLP(STATE, ACTION)
    state, actions = _inputs(1, 256, torch.float32)
    pointers = []
    for _ in range(2):
        with torch.no_grad():
            energy(state, actions)
            with torch.autocast("cpu", dtype=torch.bfloat16):
                energy(state, actions)
        pointers.append(
            [
                buffer.data_ptr()
                for dtype in (torch.float32, torch.bfloat16)
                for buffer in energy._workspace.buffers(256, 256, dtype, state.device)
            ]
        )
    assert pointers[0] == pointers[1]
    assert len(set(pointers[0])) == 4


@pytest.mark.skipif(
    fused_linear(torch.zeros(1, dtype=torch.bfloat16)) is None,
    reason="this torch build has no oneDNN linear with a fused activation",
)
@pytest.mark.parametrize("batch", [1, 3])
def test_the_fused_bfloat16_layers_give_the_energies_of_the_unfused_ones(
    batch: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """oneDNN's linear with its Leaky ReLU fused computes what addmm then Leaky ReLU compute in
    bfloat16, within bfloat16's rounding: both are as far from float32 as each other."""
    torch.manual_seed(0)
    energy = EnergyMLP(STATE, ACTION)
    state, actions = _inputs(batch, 256, torch.float32)

    def energies() -> torch.Tensor:
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
            return energy(state, actions).float()

    fused = energies()
    monkeypatch.setattr(search_plan, "fused_linear", lambda hidden: None)
    energy._workspace = HiddenWorkspace()  # a new plan, made without the fused kernel
    unfused = energies()
    with torch.no_grad():
        reference = energy(state, actions)
    spread = float(reference.std())
    assert not torch.equal(fused, unfused)  # the two paths did run
    assert float((fused - reference).abs().max()) <= 0.05 * spread
    assert float((unfused - reference).abs().max()) <= 0.05 * spread
    assert float((fused - unfused).abs().max()) <= 0.05 * spread


def test_a_checkpoint_of_the_concatenated_layout_loads_unchanged() -> None:
    """The recorded checkpoints' energy (written before the split) loads strictly, key for key."""
    stored = load_file(FIXTURES / "mlp_uniform" / "model.safetensors")
    weights = {k.removeprefix("energy."): v for k, v in stored.items() if k.startswith("energy.")}
    energy = EnergyMLP(6, 3, hidden_dim=16, layers=2)
    assert (
        sorted(energy.state_dict())
        == sorted(weights)
        == sorted(["net.0.weight", "net.0.bias", "net.2.weight", "net.2.bias", "net.4.weight", "net.4.bias"])
    )
    energy.load_state_dict(weights, strict=True)
    state, actions = torch.randn(2, 6), torch.rand(2, 9, 3)
    with torch.no_grad():
        assert torch.allclose(energy(state, actions), ConcatenatedEnergy(energy)(state, actions), atol=1e-6)


@pytest.fixture(scope="module")
def trained_energy() -> EnergyMLP:
    """The policy's default MLP (4 x 256) after 80 InfoNCE steps on a = tanh(M s): a landscape with a
    minimum per state, as bfloat16 has to find it."""
    torch.manual_seed(0)
    generator = torch.Generator().manual_seed(0)
    energy = EnergyMLP(STATE, ACTION)
    optimiser = torch.optim.Adam(energy.parameters(), lr=1e-3)
    mixing = 0.3 * torch.randn((STATE, ACTION), generator=generator)
    low, high = -torch.ones(ACTION), torch.ones(ACTION)
    for _ in range(80):
        state = 2 * torch.rand((64, STATE), generator=generator) - 1
        positive = torch.tanh(state @ mixing).unsqueeze(1)
        scores = energy(
            state, torch.cat((positive, uniform_counter_examples(64, 63, low, high, generator)), 1)
        )
        loss = info_nce_loss(scores[:, 0], scores[:, 1:])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    return energy.eval()


def _policy(dtype: str, method: str, energy: EnergyMLP, seed: int = 3) -> XekbcIBCPolicy:
    """An xekbc_ibc policy over 5 joints whose energy is ``energy``, its search in ``dtype``."""
    joints = PolicyFeature(type=FeatureType.STATE, shape=(ACTION,))
    config = XekbcIBCConfig(
        input_features={OBS_STATE: joints},
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(ACTION,))},
        device="cpu",
        inference=method,
        inference_dtype=dtype,
        inference_seed=seed,
    )
    policy = XekbcIBCPolicy(config)
    policy.energy.load_state_dict(energy.state_dict())
    return policy.eval()


@pytest.mark.parametrize("method", ["importance_sampling", "softmax_resampling"])
def test_bfloat16_selects_actions_within_the_stated_tolerance_of_float32(method: str, trained_energy) -> None:  # noqa: ANN001
    generator = torch.Generator().manual_seed(5)
    state = 2 * torch.rand((64, STATE), generator=generator) - 1
    batch = {
        OBS_STATE: state[:, :ACTION],
        OBS_VELOCITY: state[:, ACTION:],
        OBS_SCALED_STATE: state[:, :ACTION],
        MEAN_STEP: torch.zeros(ACTION),
    }
    picks = {}
    for name, dtype, seed in (
        ("float32", "float32", 3),
        ("bfloat16", "bfloat16", 3),
        ("reseeded", "float32", 4),
    ):
        policy = _policy(dtype, method, trained_energy, seed)
        policy.reset()
        picks[name] = policy.select_action(dict(batch))
        assert picks[name].dtype == torch.float32 and picks[name].shape == (64, ACTION)
    with torch.no_grad():
        scores = {k: trained_energy(state, a.unsqueeze(1))[:, 0] for k, a in picks.items()}
        uniform = uniform_counter_examples(64, 256, -torch.ones(ACTION), torch.ones(ACTION), generator)
        spread = float(trained_energy(state, uniform).std(dim=1).mean())
    gap = (scores["bfloat16"] - scores["float32"]) / spread
    distance = (picks["bfloat16"] - picks["float32"]).abs().amax(dim=1)
    sampling = (picks["reseeded"] - picks["float32"]).abs().amax(dim=1)  # the float32 search's own spread
    assert not torch.equal(picks["bfloat16"], picks["float32"])  # bfloat16 did run
    assert float(gap.max()) <= BF16_WORST_GAP, float(gap.max())
    assert float(gap.median()) <= BF16_MEDIAN_GAP, float(gap.median())
    # bfloat16 moves the median pick no more than another sampling seed moves float32's
    assert float(distance.median()) <= float(sampling.median()), (
        float(distance.median()),
        float(sampling.median()),
    )


def test_the_bare_search_names_an_unknown_evaluation_dtype() -> None:
    energy = EnergyMLP(STATE, ACTION)
    with pytest.raises(ValueError, match="float16"):
        search(
            "importance_sampling",
            energy,
            torch.zeros(1, STATE),
            torch.zeros(ACTION),
            SamplerConfig(),
            None,
            "float16",
        )


def test_the_configuration_refuses_an_unknown_inference_dtype() -> None:
    joints = PolicyFeature(type=FeatureType.STATE, shape=(ACTION,))
    with pytest.raises(ValueError, match="inference_dtype"):
        XekbcIBCConfig(input_features={OBS_STATE: joints}, inference_dtype="float16")
