"""How the MLP energy evaluates a search's candidates without gradients: a plan of its layers made
once per change of the weights, the row count or the evaluation dtype, and buffers kept between calls.

The plan holds the first layer's action columns, the hidden layers' weights in the evaluation dtype
(in oneDNN's layout for bfloat16 on a CPU, where ``fused_linear`` runs each layer with its Leaky
ReLU in one pass) and the last layer, so that a search's rounds do the layers' arithmetic and
little else: no casts, no layer-sized allocations in float32, no lookups of the module tree.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

# Largest hidden buffer kept between calls (bytes); bigger evaluations (a whole dataset's states at
# once) allocate as they go.
WORKSPACE_LIMIT_BYTES = 16 << 20


def fused_linear(hidden: torch.Tensor) -> Callable[..., torch.Tensor] | None:
    """oneDNN's linear with a fused activation, ``op(x, weight, bias, "leaky_relu", [slope], "")``
    (the kernel TorchInductor emits on CPUs), for bfloat16 ``hidden`` on a CPU where this build of
    torch has it; else None. One pass per layer where addmm first copies the bias into its output
    and Leaky ReLU then reads the result again (about a fifth of the layer's time at 256 rows)."""
    if (
        hidden.device.type != "cpu"
        or hidden.dtype != torch.bfloat16
        or not torch.backends.mkldnn.is_available()
    ):
        return None
    return getattr(torch.ops.mkldnn, "_linear_pointwise", None)


def _packed(weight: torch.Tensor, rows: int) -> torch.Tensor:
    """A bfloat16 weight reordered into oneDNN's layout for products of ``rows`` rows, which the
    fused kernel then skips reordering each call (about 15 us of a 256-row layer's 90); the weight
    as it is where this build of torch has no reorder."""
    reorder = getattr(torch.ops.mkldnn, "_reorder_linear_weight", None)
    return weight if reorder is None else reorder(weight, rows)


def _stamp(linears: tuple[nn.Linear, ...]) -> tuple:
    """What identifies the weights' present values: each parameter's version and storage."""
    return tuple((p._version, p.data_ptr()) for layer in linears for p in (layer.weight, layer.bias))


@dataclass(frozen=True)
class SearchPlan:
    """The MLP's layers ready for ``rows`` candidates in ``dtype``: first and last layer in the
    weights' own precision, the hidden ones in ``dtype``."""

    stamp: tuple
    rows: int
    dtype: torch.dtype
    action_weight: torch.Tensor  # (A, H): the first layer's action columns, transposed
    first_slope: float
    hidden: tuple[tuple[torch.Tensor, torch.Tensor, float], ...]  # (weight, bias, slope) per layer
    last_weight: torch.Tensor
    last_bias: torch.Tensor
    buffers: tuple[torch.Tensor, torch.Tensor]  # (rows, H) in dtype
    full: torch.Tensor  # (rows, H) in the weights' precision: the first layer, the last one's input
    fused: Callable[..., torch.Tensor] | None

    def energies(self, state_part: torch.Tensor, flat: torch.Tensor) -> torch.Tensor:
        """Energies (M,) of candidates (M, A) whose states' first-layer share is ``state_part``
        (B, H), the M rows being B states' candidates in turn."""
        full, width = self.full, self.full.shape[1]
        part, flat = state_part.to(full.dtype), flat.to(full.dtype)
        if part.shape[0] == 1:
            torch.addmm(part, flat, self.action_weight, out=full)
        else:
            torch.mm(flat, self.action_weight, out=full)
            full.view(part.shape[0], -1, width).add_(part.unsqueeze(1))
        hidden = F.leaky_relu(full, self.first_slope, inplace=True)
        if self.hidden and self.dtype != full.dtype:
            hidden = self.buffers[0].copy_(full)
        for index, (weight, bias, slope) in enumerate(self.hidden):
            if self.fused is not None:  # the fused kernel writes a new output: it takes no out=
                hidden = self.fused(hidden, weight, bias, "leaky_relu", [slope], "")
            else:
                out = self.buffers[(index + 1) % 2]
                hidden = F.leaky_relu(torch.addmm(bias, hidden, weight, out=out), slope, inplace=True)
        if hidden.dtype != full.dtype:
            hidden = full.copy_(hidden)
        return F.linear(hidden, self.last_weight, self.last_bias).view(-1)


class HiddenWorkspace:
    """Two (M, H) buffers per evaluation dtype that the hidden layers write into in turn, and the
    ``SearchPlan`` of each dtype, kept from call to call and renewed when the row count or a
    weight's values change (so that float32 and bfloat16 searches in turn keep theirs). Not shared
    between threads."""

    def __init__(self) -> None:
        self._buffers: dict[tuple[torch.dtype, torch.device], tuple[torch.Tensor, torch.Tensor]] = {}
        self._plans: dict[tuple[torch.dtype, torch.device], SearchPlan] = {}

    def buffers(
        self, rows: int, width: int, dtype: torch.dtype, device: torch.device
    ) -> tuple[torch.Tensor, torch.Tensor] | None:
        """Two (rows, width) buffers of ``dtype`` on ``device``, or None above the size limit."""
        if rows * width * dtype.itemsize > WORKSPACE_LIMIT_BYTES:
            return None
        key = (dtype, torch.device(device))
        kept = self._buffers.get(key)
        if kept is None or kept[0].shape != (rows, width):
            kept = self._buffers[key] = tuple(
                torch.empty((rows, width), dtype=dtype, device=device) for _ in range(2)
            )
        return kept

    def plan(
        self,
        linears: tuple[nn.Linear, ...],
        slopes: tuple[float, ...],
        state_dim: int,
        rows: int,
        dtype: torch.dtype,
        device: torch.device,
    ) -> SearchPlan | None:
        """The plan of an MLP of ``linears`` with Leaky ReLUs of ``slopes`` between them, for
        ``rows`` candidates evaluated in ``dtype``, or None when its buffers would exceed the size
        limit."""
        stamp = _stamp(linears)
        key = (dtype, device)
        kept = self._plans.get(key)
        if kept is not None and kept.rows == rows and kept.stamp == stamp:
            return kept
        first, last = linears[0], linears[-1]
        width, precision = first.out_features, first.weight.dtype
        buffers = self.buffers(rows, width, dtype, device)
        full = buffers if dtype == precision else self.buffers(rows, width, precision, device)
        if buffers is None or full is None:
            return None
        fused = fused_linear(buffers[0])
        hidden = []
        for layer, slope in zip(linears[1:-1], slopes[1:], strict=True):
            weight = layer.weight.detach().to(dtype)
            weight = _packed(weight, rows) if fused is not None else weight.t()
            hidden.append((weight, layer.bias.detach().to(dtype), slope))
        kept = self._plans[key] = SearchPlan(
            stamp=stamp,
            rows=rows,
            dtype=dtype,
            action_weight=first.weight.detach()[:, state_dim:].t(),
            first_slope=slopes[0],
            hidden=tuple(hidden),
            last_weight=last.weight.detach(),
            last_bias=last.bias.detach(),
            buffers=buffers,
            full=full[0],
            fused=fused,
        )
        return kept
