"""The wells energy: several quadratic wells per state, placed and weighted by one MLP of the state.
One well is the quadratic energy; InfoNCE on steps that leave a state two ways puts a well on each;
its minimum is the heaviest well's centre, or the well of the previous step."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_xekbc.ebm import (
    QuadraticEnergy,
    SamplerConfig,
    WellsEnergy,
    info_nce_loss,
    uniform_counter_examples,
)
from lerobot_xekbc.policy import XekbcIBCConfig
from lerobot_xekbc.policy.action_search import search

DIM = 3


def test_one_well_is_the_quadratic_energy() -> None:
    torch.manual_seed(0)
    wells, quadratic = WellsEnergy(4, DIM, modes=1, hidden_dim=16, layers=2), QuadraticEnergy(4, DIM, 16, 2)
    with torch.no_grad():
        for mine, theirs in zip(wells.trunk, quadratic.centre, strict=True):
            if isinstance(mine, torch.nn.Linear):
                rows = theirs.weight.shape[0]
                mine.weight[:rows].copy_(theirs.weight)
                mine.bias[:rows].copy_(theirs.bias)
    states, actions = torch.randn(5, 4), torch.randn(5, 7, DIM)
    assert torch.allclose(wells(states, actions), quadratic(states, actions), atol=1e-5)
    assert torch.allclose(wells.minimum(states), quadratic.minimum(states), atol=1e-6)


def test_the_energy_is_minus_the_log_sum_of_the_wells() -> None:
    torch.manual_seed(1)
    energy = WellsEnergy(4, DIM, modes=3, hidden_dim=8, layers=1)
    states, actions = torch.randn(2, 4), torch.randn(2, 5, DIM)
    centres, log_weights = energy.state_part(states)
    assert centres.shape == (2, 3, DIM) and torch.allclose(log_weights.exp().sum(-1), torch.ones(2))
    precision = energy.log_precision.exp()
    by_hand = torch.stack(
        [
            -torch.logsumexp(
                torch.stack(
                    [
                        log_weights[b, k] - 0.5 * (precision * (actions[b, n] - centres[b, k]) ** 2).sum()
                        for k in range(3)
                    ]
                ),
                0,
            )
            for b in range(2)
            for n in range(5)
        ]
    ).reshape(2, 5)
    assert torch.allclose(energy(states, actions), by_hand, atol=1e-5)


def two_way_steps(count: int, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """States (count, 2) and steps (count, DIM): from every state, half the steps go +c, half -c."""
    states = torch.rand((count, 2), generator=generator) * 2 - 1
    sign = torch.where(torch.rand(count, generator=generator) < 0.5, 1.0, -1.0)
    steps = sign[:, None] * torch.tensor([0.6, -0.3, 0.4]) + 0.02 * torch.randn(
        (count, DIM), generator=generator
    )
    return states, steps


def trained_wells(modes: int) -> WellsEnergy:
    """InfoNCE with uniform counter-examples over [-1, 1]^3 on ``two_way_steps``."""
    generator = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    energy = WellsEnergy(2, DIM, modes=modes, hidden_dim=32, layers=2)
    optimiser = torch.optim.Adam(energy.parameters(), lr=3e-3)
    ones = torch.ones(DIM)
    for _ in range(500):
        states, steps = two_way_steps(128, generator)
        negatives = uniform_counter_examples(128, 64, -ones, ones, generator)
        energies = energy(states, torch.cat((steps.unsqueeze(1), negatives), 1))
        loss = info_nce_loss(energies[:, 0], energies[:, 1:])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    return energy.eval()


def test_infonce_puts_a_well_on_each_way_and_the_previous_step_chooses_between_them() -> None:
    energy = trained_wells(modes=2)
    c = torch.tensor([0.6, -0.3, 0.4])
    states, _ = two_way_steps(200, torch.Generator().manual_seed(5))
    with torch.no_grad():
        centres, log_weights = energy.state_part(states)
        nearest = torch.minimum((centres - c).norm(dim=-1), (centres + c).norm(dim=-1))
        plus_well = (centres - c).norm(dim=-1) < (centres + c).norm(dim=-1)
    assert float(nearest.max()) < 0.15, nearest.max()  # every well on one of the two ways...
    assert bool((plus_well.sum(-1) == 1).all())  # ...one well on each
    assert float(log_weights.exp().min()) > 0.25  # both about as likely
    sampler = SamplerConfig()
    for way in (c, -c):
        previous = (way + 0.1).expand(200, DIM)
        picks = search(
            "minimum",
            energy,
            states,
            torch.zeros(DIM),
            sampler,
            start="previous_step",
            previous_step=previous,
        )
        assert float((picks - way).norm(dim=-1).max()) < 0.15, way
    alone = search("minimum", energy, states, torch.zeros(DIM), sampler)  # the heaviest well, either way
    assert float(torch.minimum((alone - c).norm(dim=-1), (alone + c).norm(dim=-1)).max()) < 0.15


def test_the_configuration_takes_the_wells_energy_and_its_minimum() -> None:
    joints = PolicyFeature(type=FeatureType.STATE, shape=(DIM,))
    features = {"input_features": {OBS_STATE: joints}, "output_features": {ACTION: joints}}
    config = XekbcIBCConfig(**features, energy="wells", energy_modes=3, inference="minimum")
    assert config.energy_modes == 3
    with pytest.raises(ValueError, match="energy_modes must be >= 1"):
        XekbcIBCConfig(**features, energy="wells", energy_modes=0)
    from lerobot_xekbc.policy.modeling_xekbc_ibc import make_energy

    energy = make_energy(config, DIM)
    assert isinstance(energy, WellsEnergy) and energy.modes == 3 and energy.state_dim == 2 * DIM
