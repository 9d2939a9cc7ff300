"""InfoNCE over counter-examples (eqs. 26-28): uniform ones, ones drawn where the data's actions lie,
and ones drawn around where the energy is lowest now.

Counter-examples drawn from a proposal q other than the uniform box change what InfoNCE learns
(log p(a|s) - log q(a)); ``proposal_log_density`` gives log q so that the loss can add it back to
every candidate's energy (the sampled-softmax correction) and the energy keeps modelling p(a|s).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
import torch.nn.functional as F


def uniform_counter_examples(
    batch: int, count: int, low: torch.Tensor, high: torch.Tensor, generator: torch.Generator | None = None
) -> torch.Tensor:
    """(batch, count, A) actions drawn uniformly inside the box [low, high]."""
    unit = torch.rand((batch, count, low.shape[-1]), generator=generator, device=low.device, dtype=low.dtype)
    return low + (high - low) * unit


def batch_counter_examples(
    sources: torch.Tensor,
    batch: int,
    count: int,
    std: float,
    low: torch.Tensor,
    high: torch.Tensor,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """(batch, count, A): demonstrated actions picked uniformly among ``sources`` (M, A), each moved by
    N(0, std^2) and kept inside [low, high]. They lie where the data's actions do, so telling them
    from a state's own action takes the state; uniform ones mostly lie where no action is."""
    pick = torch.randint(0, sources.shape[0], (batch, count), generator=generator, device=sources.device)
    noise = torch.randn(
        (batch, count, sources.shape[-1]), generator=generator, device=sources.device, dtype=sources.dtype
    )
    return torch.maximum(torch.minimum(sources[pick] + std * noise, high), low)


def _gaussian_log_normaliser(std: float, dim: int) -> float:
    """The log of the peak density of an isotropic normal with ``std`` in ``dim`` dimensions."""
    return -dim * math.log(std * math.sqrt(2 * math.pi))


def _mixed_with_uniform(
    candidates: torch.Tensor,
    low: torch.Tensor,
    high: torch.Tensor,
    share: float,
    log_kernel: Callable[[], torch.Tensor],
) -> torch.Tensor:
    """log((1 - share) U(a) + share K(a)) (B, N), U uniform in [low, high], log K from ``log_kernel``
    (computed only when ``share`` > 0)."""
    log_uniform = -torch.log(high - low).sum()
    if share <= 0.0:
        return log_uniform.expand(candidates.shape[:-1])
    kernel = log_kernel()
    if share >= 1.0:
        return kernel
    return torch.logaddexp(math.log(1.0 - share) + log_uniform, math.log(share) + kernel)


def proposal_log_density(
    candidates: torch.Tensor,
    sources: torch.Tensor,
    batch_share: float,
    std: float,
    low: torch.Tensor,
    high: torch.Tensor,
) -> torch.Tensor:
    """log q(a) (B, N) of candidates (B, N, A) under the counter-example proposal: uniform in the box
    [low, high] with weight 1 - ``batch_share``, and with weight ``batch_share`` a Gaussian (``std``)
    around one of ``sources`` (M, A), picked uniformly, as ``batch_counter_examples`` draws them."""

    def log_kernel() -> torch.Tensor:
        # (B, N, M) squared distances from every candidate to every source, |c|^2 + |s|^2 - 2 c.s
        norms = candidates.pow(2).sum(-1, keepdim=True) + sources.pow(2).sum(-1)
        squared = torch.baddbmm(
            norms, candidates, sources.T.expand(candidates.shape[0], -1, -1), alpha=-2.0
        ).clamp_min_(0.0)
        exponent = squared.mul_(-0.5 / std**2)
        peak = exponent.amax(dim=-1, keepdim=True)
        log_sum = exponent.sub_(peak).exp_().sum(dim=-1).log_() + peak[..., 0]  # logsumexp, in place
        return log_sum - math.log(sources.shape[0]) + _gaussian_log_normaliser(std, sources.shape[-1])

    return _mixed_with_uniform(candidates, low, high, batch_share, log_kernel)


def centred_counter_examples(
    centre: torch.Tensor,
    count: int,
    std: float,
    low: torch.Tensor,
    high: torch.Tensor,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """(B, count, A): each state's ``centre`` (B, A) moved by N(0, std^2), kept inside [low, high].
    Centred on the energy's current minimum they sample where the model puts its mass, so InfoNCE
    keeps a gradient near the demonstrated action once the uniform ones all score far above it."""
    noise = torch.randn(
        (centre.shape[0], count, centre.shape[-1]),
        generator=generator,
        device=centre.device,
        dtype=centre.dtype,
    )
    return torch.maximum(torch.minimum(centre.unsqueeze(1) + std * noise, high), low)


def centred_proposal_log_density(
    candidates: torch.Tensor,
    centre: torch.Tensor,
    centred_share: float,
    std: float,
    low: torch.Tensor,
    high: torch.Tensor,
) -> torch.Tensor:
    """log q(a) (B, N) of candidates (B, N, A): uniform in the box [low, high] with weight
    1 - ``centred_share``, and with weight ``centred_share`` a Gaussian (``std``) around each
    state's ``centre`` (B, A), as ``centred_counter_examples`` draws them."""

    def log_kernel() -> torch.Tensor:
        squared = (candidates - centre.unsqueeze(1)).square().sum(dim=-1)
        return -0.5 * squared / std**2 + _gaussian_log_normaliser(std, candidates.shape[-1])

    return _mixed_with_uniform(candidates, low, high, centred_share, log_kernel)


def info_nce_loss(
    positive_energy: torch.Tensor,
    negative_energy: torch.Tensor,
    reduction: str = "mean",
    log_proposal: torch.Tensor | None = None,
) -> torch.Tensor:
    """-log P(a | s, {a~}) with P = exp(-E(s,a)) / (exp(-E(s,a)) + sum_j exp(-E(s,a~_j))).

    positive_energy (B,), negative_energy (B, N_neg). With ``log_proposal`` (B, 1 + N_neg; the
    positive first), every logit becomes -E - log q: the energy then models p(a|s) whatever q drew
    the counter-examples, rather than p(a|s) / q(a).
    """
    logits = -torch.cat((positive_energy.unsqueeze(1), negative_energy), dim=1)
    if log_proposal is not None:
        logits = logits - log_proposal
    target = torch.zeros(logits.shape[0], dtype=torch.long, device=logits.device)
    return F.cross_entropy(logits, target, reduction=reduction)
