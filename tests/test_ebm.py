"""The InfoNCE counter-example proposals and the correction that keeps the energy a model of p(a|s)."""

from __future__ import annotations

import math

import torch

from lerobot_xekbc.ebm import batch_counter_examples, info_nce_loss, proposal_log_density, uniform_counter_examples


def test_the_proposal_density_is_a_density_and_the_one_batch_counter_examples_are_drawn_from() -> None:
    generator = torch.Generator().manual_seed(0)
    low, high = -torch.ones(2), torch.ones(2)
    sources = 0.6 * torch.rand((8, 2), generator=generator) - 0.3
    # It integrates to one over the box (Monte Carlo with uniform points).
    points = uniform_counter_examples(1, 200_000, low, high, generator)
    density = proposal_log_density(points, sources, 0.5, 0.05, low, high).exp()
    assert abs(float(density.mean() * 4.0) - 1.0) < 0.02
    # Its batch part is the law of batch_counter_examples: the share of draws inside a small disc
    # around a source matches the integral of the kernel part over that disc.
    draws = batch_counter_examples(sources, 1, 100_000, 0.05, low, high, generator)[0]
    inside = ((draws - sources[0]).norm(dim=1) < 0.05).float().mean()
    kernel_share = (proposal_log_density(points, sources, 1.0, 0.05, low, high).exp()
                    * ((points[0] - sources[0]).norm(dim=1) < 0.05)).mean() * 4.0  # fmt: skip
    assert abs(float(inside - kernel_share)) < 0.01
    # With no batch share it is the uniform density.
    assert torch.allclose(proposal_log_density(points[:, :10], sources, 0.0, 0.05, low, high), torch.tensor(-math.log(4.0)))


def _fit_gaussian_energy(correct: bool) -> tuple[float, float]:
    """(mean, std) of a quadratic energy trained by InfoNCE on a+ ~ N(0.3, 0.1^2), with half of the
    counter-examples drawn around other positives of the batch."""
    generator = torch.Generator().manual_seed(0)
    mean, log_std = torch.zeros(1, requires_grad=True), torch.zeros(1, requires_grad=True)
    optimiser = torch.optim.Adam([mean, log_std], lr=0.03)
    low, high = -torch.ones(1), torch.ones(1)
    for _ in range(600):
        positive = 0.3 + 0.1 * torch.randn((256, 1, 1), generator=generator)
        sources = positive[:32, 0]
        candidates = torch.cat((positive, uniform_counter_examples(256, 32, low, high, generator),
                                batch_counter_examples(sources, 256, 32, 0.05, low, high, generator)), dim=1)  # fmt: skip
        energy = ((candidates[..., 0] - mean) / log_std.exp()).pow(2) / 2
        log_q = proposal_log_density(candidates, sources, 0.5, 0.05, low, high) if correct else None
        loss = info_nce_loss(energy[:, 0], energy[:, 1:], log_proposal=log_q)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    return float(mean.detach()), float(log_std.detach().exp())


def test_the_proposal_correction_recovers_the_distribution_batch_counter_examples_would_flatten() -> None:
    mean, std = _fit_gaussian_energy(correct=True)
    assert abs(mean - 0.3) < 0.02 and abs(std - 0.1) < 0.015, (mean, std)
    # Uncorrected, InfoNCE learns p(a) / q(a): with q piled up where the positives are, far too wide.
    _, flat_std = _fit_gaussian_energy(correct=False)
    assert flat_std > 1.25 * std, (flat_std, std)
