"""InfoNCE over uniform counter-examples (eqs. 26-28)."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def uniform_counter_examples(
    batch: int, count: int, low: torch.Tensor, high: torch.Tensor, generator: torch.Generator | None = None
) -> torch.Tensor:
    """(batch, count, A) actions drawn uniformly inside the box [low, high]."""
    unit = torch.rand((batch, count, low.shape[-1]), generator=generator, device=low.device, dtype=low.dtype)
    return low + (high - low) * unit


def info_nce_loss(positive_energy: torch.Tensor, negative_energy: torch.Tensor, reduction: str = "mean") -> torch.Tensor:
    """-log P(a | s, {a~}) with P = exp(-E(s,a)) / (exp(-E(s,a)) + sum_j exp(-E(s,a~_j))).

    positive_energy (B,), negative_energy (B, N_neg).
    """
    logits = -torch.cat((positive_energy.unsqueeze(1), negative_energy), dim=1)
    target = torch.zeros(logits.shape[0], dtype=torch.long, device=logits.device)
    return F.cross_entropy(logits, target, reduction=reduction)
