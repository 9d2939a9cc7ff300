"""The InfoNCE counter-example proposals, the correction that keeps the energy a model of p(a|s), and
what counter-examples around the model's own minimum change."""

from __future__ import annotations

import math

import torch

from lerobot_xekbc.ebm import (
    QuadraticEnergy,
    batch_counter_examples,
    centred_counter_examples,
    centred_proposal_log_density,
    info_nce_loss,
    proposal_log_density,
    uniform_counter_examples,
)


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
    kernel_share = (
        proposal_log_density(points, sources, 1.0, 0.05, low, high).exp()
        * ((points[0] - sources[0]).norm(dim=1) < 0.05)
    ).mean() * 4.0
    assert abs(float(inside - kernel_share)) < 0.01
    # With no batch share it is the uniform density.
    assert torch.allclose(
        proposal_log_density(points[:, :10], sources, 0.0, 0.05, low, high), torch.tensor(-math.log(4.0))
    )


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
        candidates = torch.cat(
            (
                positive,
                uniform_counter_examples(256, 32, low, high, generator),
                batch_counter_examples(sources, 256, 32, 0.05, low, high, generator),
            ),
            dim=1,
        )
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


def test_the_centred_proposal_density_is_a_density_and_the_one_centred_counter_examples_are_drawn_from() -> (
    None
):
    generator = torch.Generator().manual_seed(0)
    low, high = -torch.ones(2), torch.ones(2)
    centre = torch.tensor([[0.2, -0.1], [-0.4, 0.3]])
    points = uniform_counter_examples(2, 200_000, low, high, generator)
    density = centred_proposal_log_density(points, centre, 0.5, 0.1, low, high).exp()
    assert torch.allclose(density.mean(dim=1) * 4.0, torch.ones(2), atol=0.02)
    # Its centred part is the law of centred_counter_examples, per state.
    draws = centred_counter_examples(centre, 100_000, 0.1, low, high, generator)
    for b in range(2):
        inside = ((draws[b] - centre[b]).norm(dim=1) < 0.1).float().mean()
        share = (
            centred_proposal_log_density(points, centre, 1.0, 0.1, low, high)[b].exp()
            * ((points[b] - centre[b]).norm(dim=1) < 0.1)
        ).mean() * 4.0
        assert abs(float(inside - share)) < 0.01
        assert abs(float(draws[b].mean(dim=0).sub(centre[b]).abs().max())) < 0.005
    with_no_share = centred_proposal_log_density(points[:, :10], centre, 0.0, 0.1, low, high)
    assert torch.allclose(with_no_share, torch.tensor(-math.log(4.0)))


def _fit_quadratic_energy(model_share: float, seed: int = 0) -> float:
    """RMS error (normalised units) of the minimum of a quadratic energy trained by InfoNCE on
    a+ = m(s) + N(0, 0.03^2) in 6-D, against the true conditional mean m(s), with ``model_share``
    of 128 counter-examples drawn around the energy's current minimum (the rest uniform)."""
    generator = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    energy = QuadraticEnergy(1, 6, hidden_dim=32, layers=2)
    optimiser = torch.optim.Adam(energy.parameters(), lr=3e-3)
    low, high = -torch.ones(6), torch.ones(6)
    direction = torch.linspace(-0.5, 0.5, 6)

    def mean_action(state: torch.Tensor) -> torch.Tensor:
        return torch.sin(2 * state) * direction

    model = int(128 * model_share)
    for _ in range(400):
        state = 2 * torch.rand((256, 1), generator=generator) - 1
        positive = (mean_action(state) + 0.03 * torch.randn((256, 6), generator=generator)).unsqueeze(1)
        with torch.no_grad():
            centre = energy.minimum(state).clamp(-1, 1)
        negatives = [uniform_counter_examples(256, 128 - model, low, high, generator)]
        if model:
            negatives.append(centred_counter_examples(centre, model, 0.1, low, high, generator))
        candidates = torch.cat((positive, *negatives), dim=1)
        log_q = (
            centred_proposal_log_density(candidates, centre, model_share, 0.1, low, high) if model else None
        )
        scores = energy(state, candidates)
        loss = info_nce_loss(scores[:, 0], scores[:, 1:], log_proposal=log_q)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    state = torch.linspace(-1, 1, 101).unsqueeze(1)
    with torch.no_grad():
        return float((energy.minimum(state) - mean_action(state)).square().mean().sqrt())


def test_counter_examples_around_the_model_minimum_place_it_where_uniform_ones_cannot() -> None:
    """In 6-D, 128 uniform counter-examples all lie far outside a well of width 0.03, so InfoNCE
    saturates and the minimum stays where chance puts it; drawn around the current minimum (and
    corrected for), they keep the loss informative and the minimum lands on the conditional mean."""
    uniform = sum(_fit_quadratic_energy(0.0, seed) for seed in (0, 1)) / 2
    centred = sum(_fit_quadratic_energy(0.5, seed) for seed in (0, 1)) / 2
    assert centred < 0.015, centred
    assert uniform > 2 * centred, (uniform, centred)
