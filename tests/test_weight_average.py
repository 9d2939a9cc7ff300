"""``ema_decay``: the policy keeps a moving average of its energy's weights while it trains, searches
that average at inference, and saves, reloads and resumes it with LeRobot's own code."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from policy_fixtures import REPO_ID, small_lerobot_train, training_batches, write_dataset
from torch import nn

from lerobot_xekbc.policy.weight_average import WARM_UP, WeightAverage


@pytest.fixture(scope="module")
def meta(tmp_path_factory):  # noqa: ANN001, ANN201
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata(REPO_ID, root=write_dataset(tmp_path_factory.mktemp("three") / "data"))


def test_the_average_follows_the_weights_with_its_warm_up_then_its_decay() -> None:
    network = nn.Linear(2, 1)
    with torch.no_grad():
        network.weight.zero_()
    average = WeightAverage(network, decay=0.9)
    expected = torch.zeros_like(network.weight)
    with torch.no_grad():
        network.weight.fill_(1.0)
    for n in range(40):
        decay = min(0.9, (1 + n) / (WARM_UP + n))
        assert average.current_decay() == pytest.approx(decay)
        average.update(network)
        expected = decay * expected + (1 - decay) * 1.0
        assert torch.allclose(average.average.weight, expected)
    assert int(average.updates) == 40 and average.count() == 40
    restored = WeightAverage(network, decay=0.9)
    restored.load_state_dict(average.state_dict())  # the loaded count, not the new one's 0
    assert restored.count() == 40
    assert restored.current_decay() == pytest.approx(min(0.9, 41 / (WARM_UP + 40)))
    restored.update(network)
    assert int(restored.updates) == 41 and restored.count() == 41
    assert 0.98 < float(average.average.weight[0, 0]) < 1.0  # nearly at the weights, never past them
    assert not any(p.requires_grad for p in average.average.parameters())
    with pytest.raises(ValueError, match=r"decay must be in \(0, 1\)"):
        WeightAverage(network, decay=1.0)


def _trained(meta, ema_decay: float | None):  # noqa: ANN001, ANN202
    from policy_fixtures import small_config

    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    torch.manual_seed(0)
    policy = PolicyWithProcessors.for_dataset(small_config(meta, ema_decay=ema_decay), meta)
    optimiser = torch.optim.Adam(policy.parameters(), lr=policy.config.optimizer_lr)
    policy.train()
    for batch in training_batches(steps=30):
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        policy.update()  # as lerobot-train calls it after each step
    return policy.eval()


def test_inference_searches_the_average_and_training_moves_the_live_weights(meta) -> None:  # noqa: ANN001
    state = {"observation.state": torch.tensor([[[0.1, -0.2, 0.3], [0.12, -0.18, 0.31]]])}
    averaged = _trained(meta, ema_decay=0.9)
    model = averaged.policy
    assert int(model.weight_average.updates) == 30  # one update per training step
    live = nn.utils.parameters_to_vector(model.energy.parameters())
    kept = nn.utils.parameters_to_vector(model.inference_energy.parameters())
    assert not torch.equal(live, kept)  # the average lags the last steps

    def act() -> torch.Tensor:
        model.reset()
        torch.manual_seed(3)
        return averaged.select_action(state)

    before = act()
    with torch.no_grad():  # spoil the live weights: inference does not read them
        for p in model.energy.parameters():
            p.add_(torch.randn_like(p))
    assert torch.equal(act(), before)

    plain = _trained(meta, ema_decay=None)
    assert plain.policy.weight_average is None and plain.policy.inference_energy is plain.policy.energy
    assert not any(name.startswith("weight_average") for name in plain.policy.state_dict())
    with pytest.raises(ValueError, match="ema_decay must be in"):
        from policy_fixtures import small_config

        small_config(meta, ema_decay=0.0)


def test_lerobot_train_saves_the_average_and_it_reloads(tmp_path: Path) -> None:
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    run = small_lerobot_train(tmp_path, "ema", "--policy.ema_decay=0.95")
    assert run.returncode == 0, run.stderr[-3000:]
    folder = tmp_path / "ema" / "checkpoints" / "last" / "pretrained_model"
    from safetensors.torch import load_file

    saved = load_file(str(folder / "model.safetensors"))
    assert int(saved["weight_average.updates"]) == 2  # the run's two steps
    reloaded = PolicyWithProcessors.from_pretrained(folder)
    for name, tensor in reloaded.policy.weight_average.state_dict().items():
        assert torch.equal(tensor, saved[f"weight_average.{name}"]), name
    assert reloaded.policy.config.ema_decay == 0.95
