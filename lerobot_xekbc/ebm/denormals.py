"""Flushing subnormal floats to zero while an energy model trains or samples.

As InfoNCE approaches 0 the gradients reach the subnormal range, where x86 CPUs run many times
slower (measured: 3.5x per training step after 100 steps); these models do not need subnormals.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch

_SUBNORMAL = 1e-40  # below float32's smallest normal number (1.2e-38)


def denormals_flushed() -> bool:
    """Whether the CPU currently flushes subnormal results to zero."""
    return float(torch.tensor(_SUBNORMAL, dtype=torch.float32) * 1.0) == 0.0


@contextmanager
def flush_denormals() -> Iterator[None]:
    """Flush subnormals inside the block and restore the previous setting after it."""
    before = denormals_flushed()
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(before)
