"""The inference search's first population: with the mean demonstrated step among it (the paper's
reading) or all uniform (IBC's); on an energy with a flat bottom the first stays at the mean step."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import nn

from lerobot_xekbc.ebm import SamplerConfig
from lerobot_xekbc.policy import XekbcIBCConfig
from lerobot_xekbc.policy.action_search import first_population, search

DIM = 5


class FlatBottom(nn.Module):
    """E(s, a) = max(0, |a - c| - r): zero on a ball of radius r around c, whatever the state."""

    def __init__(self, centre: torch.Tensor, radius: float) -> None:
        super().__init__()
        self.centre, self.radius = centre, radius

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return ((actions - self.centre).norm(dim=-1) - self.radius).clamp_min(0.0)


def test_the_first_population_holds_the_mean_step_only_when_asked() -> None:
    mean_step = torch.full((DIM,), 0.25)
    generator = torch.Generator().manual_seed(0)
    with_mean = first_population(3, 64, mean_step, generator, "mean_step")
    uniform = first_population(3, 64, mean_step, generator, "uniform")
    assert torch.equal(with_mean[:, 0], mean_step.expand(3, DIM))
    assert not (uniform == mean_step).all(dim=-1).any()
    assert uniform.abs().max() <= 1.0 and uniform.shape == (3, 64, DIM)
    with pytest.raises(ValueError, match="start must be one of"):
        first_population(1, 8, mean_step, generator, "zero")


def test_a_flat_bottom_keeps_the_search_at_the_mean_step_unless_the_start_is_uniform() -> None:
    centre, radius = torch.full((DIM,), 0.3), 0.4
    energy = FlatBottom(centre, radius)
    mean_step = centre - 0.35 * torch.ones(DIM) / DIM**0.5  # on the floor, near its edge
    states = torch.zeros(200, 2 * DIM)
    picks = {}
    for start in ("mean_step", "uniform"):
        generator = torch.Generator().manual_seed(1)
        picks[start] = search(
            "importance_sampling", energy, states, mean_step, SamplerConfig(), generator, start=start
        )
    assert torch.allclose(picks["mean_step"], mean_step.expand_as(picks["mean_step"]))
    assert ((picks["uniform"] - centre).norm(dim=-1) <= radius + 1e-6).all()  # on the floor too...
    spread = (picks["uniform"] - mean_step).norm(dim=-1)
    assert float(spread.median()) > 0.2  # ...but anywhere on it, not held at the mean step


def test_the_configuration_names_an_unknown_start() -> None:
    joints = PolicyFeature(type=FeatureType.STATE, shape=(DIM,))
    config = XekbcIBCConfig(
        input_features={OBS_STATE: joints}, output_features={ACTION: joints}, inference_start="uniform"
    )
    assert config.inference_start == "uniform"
    with pytest.raises(ValueError, match="inference_start"):
        XekbcIBCConfig(input_features={OBS_STATE: joints}, inference_start="zero")


def test_the_quadratic_energys_minimum_is_its_argmin_which_a_search_over_many_entries_falls_short_of() -> (
    None
):
    """``inference="minimum"`` returns mu(s) kept in the box; Algorithm 2 lands on a step of 0.15 in
    five entries of a 5-entry vector, and falls short of it in a 12-entry one (a cross-embodiment
    layout); an energy without a closed-form minimum is refused."""
    from lerobot_xekbc.ebm import QuadraticEnergy

    shares = {}
    for dim in (5, 12):
        energy = QuadraticEnergy(2 * dim, dim, hidden_dim=8, layers=1, log_precision=4.5)
        centre = torch.zeros(dim)
        centre[:5] = 0.15
        with torch.no_grad():
            energy.centre[-1].weight.zero_()
            energy.centre[-1].bias.copy_(centre)
        states, mean_step = torch.zeros(400, 2 * dim), torch.zeros(dim)
        sampler = SamplerConfig(samples=256, iterations=6, sigma=0.3, shrink=0.4)
        picks = search(
            "importance_sampling", energy, states, mean_step, sampler, torch.Generator().manual_seed(0)
        )
        exact = search("minimum", energy, states, mean_step, sampler)
        assert torch.equal(exact, centre.expand(400, dim))
        shares[dim] = float((picks @ centre).median() / (centre @ centre))
    assert shares[5] > 0.98 and shares[12] < 0.95, shares
    with torch.no_grad():
        energy.centre[-1].bias.fill_(3.0)  # beyond the box: kept on its edge
    assert torch.equal(search("minimum", energy, states, mean_step, sampler), torch.ones(400, 12))
    with pytest.raises(
        ValueError, match="inference 'minimum' is the quadratic or wells energy's closed-form minimum"
    ):
        search(
            "minimum", FlatBottom(torch.zeros(DIM), 0.1), torch.zeros(2, 2 * DIM), torch.zeros(DIM), sampler
        )
    joints = PolicyFeature(type=FeatureType.STATE, shape=(DIM,))
    features = {"input_features": {OBS_STATE: joints}, "output_features": {ACTION: joints}}
    with pytest.raises(
        ValueError, match="inference 'minimum' is the quadratic or wells energy's own minimum"
    ):
        XekbcIBCConfig(**features, energy="mlp", inference="minimum")


class TwoWells(nn.Module):
    """E(s, a) = min(|a - c|, |a + c|): two minima equally low, whatever the state."""

    def __init__(self, centre: torch.Tensor) -> None:
        super().__init__()
        self.centre = centre

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return torch.minimum((actions - self.centre).norm(dim=-1), (actions + self.centre).norm(dim=-1))


def test_a_warm_start_stays_in_the_well_of_the_previous_step() -> None:
    """Uniform starts split between two equal wells; started around a step in one of them (the
    previous frame's), the search stays in it; without a previous step it starts uniformly."""
    centre = torch.full((DIM,), 0.5)
    energy, states, mean_step = TwoWells(centre), torch.zeros(400, 2 * DIM), torch.zeros(DIM)
    previous = (centre + 0.1).expand(400, DIM)
    picks = {}
    for start, known in (("uniform", None), ("previous_step", previous), ("previous_step", None)):
        generator = torch.Generator().manual_seed(2)
        picks[start, known is not None] = search(
            "importance_sampling",
            energy,
            states,
            mean_step,
            SamplerConfig(),
            generator,
            start=start,
            previous_step=known,
        )
    in_first = {
        key: float(((pick - centre).norm(dim=-1) < 0.3).float().mean()) for key, pick in picks.items()
    }
    assert 0.3 < in_first["uniform", False] < 0.7, in_first
    assert 0.3 < in_first["previous_step", False] < 0.7, in_first
    assert in_first["previous_step", True] > 0.95, in_first
    population = first_population(
        4, 64, mean_step, torch.Generator().manual_seed(0), "previous_step", previous[:4]
    )
    assert torch.equal(population[:, 0], previous[:4]) and population.abs().max() <= 1.0


def test_the_policy_remembers_its_step_for_the_next_search_and_forgets_it_on_reset() -> None:
    from lerobot_xekbc.policy import XekbcIBCPolicy
    from lerobot_xekbc.policy.processor_steps import MEAN_STEP, OBS_SCALED_STATE

    joints = PolicyFeature(type=FeatureType.STATE, shape=(DIM,))
    features = {"input_features": {OBS_STATE: joints}, "output_features": {ACTION: joints}}
    batch = {
        OBS_STATE: torch.zeros(1, DIM),
        OBS_SCALED_STATE: torch.zeros(1, DIM),
        MEAN_STEP: torch.zeros(DIM),
    }
    for start, remembers in (("previous_step", True), ("uniform", False)):
        policy = XekbcIBCPolicy(XekbcIBCConfig(**features, hidden_dim=8, num_layers=1, inference_start=start))
        step = policy.select_action(dict(batch))
        assert (policy._previous_step is not None) == remembers
        if remembers:
            assert torch.equal(policy._previous_step, step)
        policy.reset()
        assert policy._previous_step is None
