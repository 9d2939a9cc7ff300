"""Derivative-free minimisation of E(s, .) over a box of actions.

Both searches evaluate E(s, .) through ``conditioned``: an energy with ``state_part`` and
``action_energies`` (``EnergyMLP``, ``QuadraticEnergy``) does its state-only work once per search,
and any other module's ``forward(state, actions)`` is called as it is. The rounds write into buffers
allocated once per search and never read a value back to the host, so the loop is the energy's own
arithmetic plus a few small tensor operations, on whatever device the tensors live.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class SamplerConfig:
    """Algorithm 2's N_sample, N_iter, sigma and k (also used by the softmax-resampling optimiser)."""

    samples: int = 256
    iterations: int = 3
    sigma: float = 0.3
    shrink: float = 0.4
    temperature: float = 1.0


def conditioned(energy: nn.Module, state: torch.Tensor) -> Callable[[torch.Tensor], torch.Tensor]:
    """E(state, .): energies (B, N) of candidates (B, N, A), the state's share computed once here."""
    if hasattr(energy, "state_part") and hasattr(energy, "action_energies"):
        part = energy.state_part(state)
        return lambda actions: energy.action_energies(part, actions)
    return lambda actions: energy(state, actions)


def _lowest(pool: torch.Tensor, scores: torch.Tensor, out: torch.Tensor) -> torch.Tensor:
    """The lowest-energy candidate of every state (B, 1, A), written into ``out``."""
    index = scores.argmin(dim=1, keepdim=True).unsqueeze(-1).expand(-1, -1, pool.shape[-1])
    return torch.gather(pool, 1, index, out=out)


def _perturbed(
    centres: torch.Tensor,
    sigma: float,
    noise: torch.Tensor,
    low: torch.Tensor,
    high: torch.Tensor,
    out: torch.Tensor,
    generator: torch.Generator | None,
) -> torch.Tensor:
    """``centres`` (broadcast to ``out``) + sigma N(0, 1), kept inside [low, high], written into ``out``."""
    torch.randn(noise.shape, generator=generator, out=noise)
    torch.add(centres, noise.mul_(sigma), out=out)  # rounded as centres + sigma * noise
    return out.clamp_(low, high)


@torch.no_grad()
def importance_sampling(
    energy: nn.Module,
    state: torch.Tensor,
    candidates: torch.Tensor,
    low: torch.Tensor,
    high: torch.Tensor,
    config: SamplerConfig,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Algorithm 2: keep the lowest-energy candidate, replicate it N_sample times, add N(0, sigma),
    shrink sigma by k, N_iter times; returns the best action (B, A)."""
    score = conditioned(energy, state)
    batch, dim = candidates.shape[0], candidates.shape[-1]
    samples = candidates.new_empty((batch, config.samples, dim))
    noise = torch.empty_like(samples)
    best = candidates.new_empty((batch, 1, dim))
    pool, sigma = candidates, config.sigma
    for _ in range(config.iterations):
        _lowest(pool, score(pool), best)
        pool = _perturbed(best, sigma, noise, low, high, samples, generator)
        pool[:, :1] = best  # the incumbent stays a candidate
        sigma *= config.shrink
    return _lowest(pool, score(pool), best)[:, 0]


@torch.no_grad()
def softmax_resampling(
    energy: nn.Module,
    state: torch.Tensor,
    candidates: torch.Tensor,
    low: torch.Tensor,
    high: torch.Tensor,
    config: SamplerConfig,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """IBC's derivative-free optimiser: resample candidates in proportion to softmax(-E / T), perturb
    them with N(0, sigma), shrink sigma, repeat; returns the lowest-energy candidate (B, A)."""
    score = conditioned(energy, state)
    batch, count, dim = candidates.shape
    samples, resampled, noise = (torch.empty_like(candidates) for _ in range(3))
    index = torch.empty((batch, count), dtype=torch.long, device=candidates.device)
    pool, sigma = candidates, config.sigma
    for _ in range(config.iterations):
        probabilities = torch.softmax(score(pool).float().div_(-config.temperature), dim=1)
        torch.multinomial(probabilities, count, replacement=True, generator=generator, out=index)
        torch.gather(pool, 1, index.unsqueeze(-1).expand(-1, -1, dim), out=resampled)
        pool = _perturbed(resampled, sigma, noise, low, high, samples, generator)
        sigma *= config.shrink
    return _lowest(pool, score(pool), candidates.new_empty((batch, 1, dim)))[:, 0]
