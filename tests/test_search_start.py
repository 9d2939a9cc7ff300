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
