"""Each counter-example proposal's log-density is the density of what its sampler draws."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_xekbc.policy.counter_examples import (
    BatchCounterExamples,
    LocalCounterExamples,
    ModelCounterExamples,
    UniformCounterExamples,
)

COUNT = 20000
BINS = 20


def _histogram_log_density(samples: torch.Tensor) -> torch.Tensor:
    """log of the empirical density of 1-D samples in [-1, 1], per bin."""
    counts = torch.histc(samples, bins=BINS, min=-1.0, max=1.0)
    return torch.log(counts.clamp_min(1) / (samples.numel() * (2.0 / BINS)))


@settings(max_examples=12, deadline=None)
@given(
    kind=st.sampled_from(["local", "batch", "model"]),
    fraction=st.floats(0.2, 1.0, allow_subnormal=False),
    std=st.floats(0.15, 0.3, allow_subnormal=False),
    centre=st.floats(-0.3, 0.3, allow_subnormal=False),
    seed=st.integers(0, 2**16),
)
def test_a_proposals_log_density_matches_its_samples(
    kind: str, fraction: float, std: float, centre: float, seed: int
) -> None:
    """Histogram of 20,000 draws (one state, one action dimension) against exp(log q) at the bin
    centres, where q has most of its mass (clipping at the box edges aside)."""
    torch.manual_seed(seed)
    choice = {"local": LocalCounterExamples, "batch": BatchCounterExamples, "model": ModelCounterExamples}[
        kind
    ]
    positive = torch.full((1, 1), centre)
    ones = torch.ones(1)
    proposal = choice(fraction=fraction, std=std).proposal(COUNT, positive, -ones, ones, lambda: positive)
    samples = proposal.sample(1, COUNT)
    edges = torch.linspace(-1, 1, BINS + 1)
    middles = ((edges[1:] + edges[:-1]) / 2).reshape(1, BINS, 1)
    expected = proposal.log_density(middles, COUNT)[0]
    measured = _histogram_log_density(samples.reshape(-1))
    inside = (middles.reshape(-1) - centre).abs() < 2 * std
    inside &= middles.reshape(-1).abs() < 1 - 2.0 / BINS
    assert (measured[inside] - expected[inside]).abs().max() < 0.25, (measured, expected)


def test_only_proposals_with_a_state_independent_density_are_corrected() -> None:
    """Uniform counter-examples have a constant density and local ones a density that depends on the
    demonstrated step itself: neither enters InfoNCE; batch and model ones do, with the mixture
    weight of the counter-examples they actually draw."""
    ones, positive = torch.ones(2), torch.zeros(3, 2)
    make = {
        "uniform": UniformCounterExamples(),
        "local": LocalCounterExamples(),
        "batch": BatchCounterExamples(fraction=0.3),
        "model": ModelCounterExamples(fraction=0.3),
    }
    proposals = {k: v.proposal(10, positive, -ones, ones, lambda: positive) for k, v in make.items()}
    assert {k: p.corrected for k, p in proposals.items()} == {
        "uniform": False,
        "local": False,
        "batch": True,
        "model": True,
    }
    far = torch.full((3, 1, 2), 0.99)  # where the kernels' density is negligible: only the uniform part
    uniform_part = math.log(1 - 0.3) - math.log(4.0)
    for kind in ("batch", "model"):
        assert proposals[kind].kernel_count == 3
        assert torch.allclose(proposals[kind].log_density(far, 10), torch.tensor(uniform_part), atol=1e-3)
    assert proposals["uniform"].sample(3, 10).shape == (3, 10, 2)
