"""Derivative-free minimisation of E(s, .) over a box of actions."""

from __future__ import annotations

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


def _clamp(actions: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    return torch.maximum(torch.minimum(actions, high), low)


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
    sigma = config.sigma
    samples = candidates
    best = None
    for _ in range(config.iterations):
        scores = energy(state, samples)
        best = samples[torch.arange(samples.shape[0]), scores.argmin(dim=1)]
        noise = torch.randn(
            (best.shape[0], config.samples, best.shape[-1]),
            generator=generator,
            device=best.device,
            dtype=best.dtype,
        )
        samples = _clamp(best.unsqueeze(1) + sigma * noise, low, high)
        samples[:, 0] = best  # the incumbent stays a candidate
        sigma *= config.shrink
    scores = energy(state, samples)
    return samples[torch.arange(samples.shape[0]), scores.argmin(dim=1)]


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
    sigma = config.sigma
    samples = candidates
    for _ in range(config.iterations):
        probabilities = torch.softmax(-energy(state, samples) / config.temperature, dim=1)
        index = torch.multinomial(probabilities, samples.shape[1], replacement=True, generator=generator)
        samples = torch.gather(samples, 1, index.unsqueeze(-1).expand(-1, -1, samples.shape[-1]))
        noise = torch.randn(samples.shape, generator=generator, device=samples.device, dtype=samples.dtype)
        samples = _clamp(samples + sigma * noise, low, high)
        sigma *= config.shrink
    scores = energy(state, samples)
    return samples[torch.arange(samples.shape[0]), scores.argmin(dim=1)]
