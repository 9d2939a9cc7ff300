"""Energies E(s, a) over state-action pairs: the paper's MLP (eq. 32) and a quadratic well around an MLP of the state.

Both split their work into a part of the state alone (``state_part``, once per state) and a part
per candidate action (``action_energies``), so that a search over N candidates does the state's
share once rather than N times; ``forward`` is the two in a row. Without gradients the MLP's hidden
layers write into buffers it keeps from call to call (``HiddenWorkspace``), so that a search's rounds
allocate no layer-sized memory, and run in autocast's dtype with weights cast once per change; in
bfloat16 on a CPU each hidden layer is oneDNN's linear with its Leaky ReLU fused (``fused_linear``).
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from itertools import islice

import torch
import torch.nn.functional as F
from torch import nn


def leaky_relu_mlp(in_dim: int, out_dim: int, hidden_dim: int, layers: int, slope: float) -> nn.Sequential:
    """``layers`` hidden layers of ``hidden_dim`` units with Leaky ReLU, then a linear map to ``out_dim``."""
    if layers < 1 or hidden_dim < 1:
        raise ValueError(
            f"the energy MLP needs at least one hidden layer of width >= 1, got {layers} x {hidden_dim}"
        )
    blocks: list[nn.Module] = []
    width = in_dim
    for _ in range(layers):
        blocks += [nn.Linear(width, hidden_dim), nn.LeakyReLU(slope)]
        width = hidden_dim
    blocks.append(nn.Linear(width, out_dim))
    return nn.Sequential(*blocks)


# Largest hidden buffer kept between calls (bytes); bigger evaluations (a whole dataset's states at
# once) allocate as they go.
WORKSPACE_LIMIT_BYTES = 16 << 20


class HiddenWorkspace:
    """Two (M, H) buffers per evaluation dtype that the hidden layers write into in turn, and the
    weights cast to a 16-bit evaluation dtype, kept from call to call and renewed when the shape
    or a weight's version changes (so that float32 and bfloat16 searches in turn keep theirs). Not
    shared between threads."""

    def __init__(self) -> None:
        self._buffers: dict[tuple[torch.dtype, torch.device], tuple[torch.Tensor, torch.Tensor]] = {}
        self._weights: dict[object, tuple[tuple, torch.Tensor]] = {}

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

    def cast(self, tensor: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
        """A parameter in ``dtype``, cast once per change of its values (its version)."""
        if tensor.dtype == dtype:
            return tensor
        stamp = (tensor._version, tensor.data_ptr(), dtype)
        kept = self._weights.get(id(tensor))
        if kept is None or kept[0] != stamp:
            kept = self._weights[id(tensor)] = (stamp, tensor.detach().to(dtype))
        return kept[1]

    def packed(self, tensor: torch.Tensor, rows: int) -> torch.Tensor:
        """A weight in bfloat16, reordered into oneDNN's layout for products of ``rows`` rows
        (``fused_linear`` then skips its own reorder each call: about 15 us of a 256-row layer's
        90), once per change of its values or of ``rows``; the plain bfloat16 cast where this
        build of torch has no reorder."""
        reorder = getattr(torch.ops.mkldnn, "_reorder_linear_weight", None)
        if reorder is None:
            return self.cast(tensor, torch.bfloat16)
        stamp = (tensor._version, tensor.data_ptr(), rows)
        key = ("packed", id(tensor))
        kept = self._weights.get(key)
        if kept is None or kept[0] != stamp:
            kept = self._weights[key] = (stamp, reorder(tensor.detach().to(torch.bfloat16), rows))
        return kept[1]


def _evaluation_dtype(like: torch.Tensor) -> torch.dtype:
    """The dtype autocast evaluates a linear layer of float32 ``like`` in, else ``like``'s own."""
    device = like.device.type
    if like.dtype == torch.float32 and torch.is_autocast_enabled(device):
        return torch.get_autocast_dtype(device)
    return like.dtype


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


def _full_precision_linear(layer: nn.Linear, hidden: torch.Tensor) -> torch.Tensor:
    """``layer(hidden)`` in float32 even under autocast: the energy's last sum, whose rounding in a
    16-bit type would be of the order of the energy gaps between nearby candidates."""
    device = hidden.device.type
    if not torch.is_autocast_enabled(device):
        return layer(hidden)
    with torch.autocast(device, enabled=False):
        return F.linear(hidden.float(), layer.weight, layer.bias)


class EnergyMLP(nn.Module):
    """Scalar energy of state-action pairs; lower means more compatible.

    Without gradients (the searches) the first layer W [s; a] + b is evaluated as
    (W_s s + b) + W_a a: the state's share once per state, broadcast over the candidates. The
    parameters (``net.0.weight``, ...) are those of the MLP over the concatenation either way.
    """

    def __init__(
        self, state_dim: int, action_dim: int, hidden_dim: int = 256, layers: int = 4, slope: float = 0.01
    ):
        super().__init__()
        self.net = leaky_relu_mlp(state_dim + action_dim, 1, hidden_dim, layers, slope)
        self.state_dim, self.action_dim = state_dim, action_dim
        self._workspace = HiddenWorkspace()

    def state_part(self, state: torch.Tensor) -> torch.Tensor:
        """W_s s + b (B, H): the first layer's share of the state (B, S)."""
        first = self.net[0]
        return F.linear(state, first.weight[:, : self.state_dim], first.bias)

    def action_energies(self, state_part: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) given ``state_part`` (B, H) of their states."""
        batch, count = actions.shape[:2]
        flat = actions.reshape(batch * count, actions.shape[-1])
        if not torch.is_grad_enabled():
            energies = self._searched_energies(state_part, flat)
            if energies is not None:
                return energies.view(batch, count)
        weight = self.net[0].weight[:, self.state_dim :].t()
        if batch == 1:  # one state: the broadcast add rides in the product
            hidden = torch.addmm(state_part, flat, weight)
        else:
            hidden = torch.mm(flat, weight).view(batch, count, -1).add_(state_part.unsqueeze(1))
            hidden = hidden.view(batch * count, -1)
        return self._rest(hidden).view(batch, count)

    def _searched_energies(self, state_part: torch.Tensor, flat: torch.Tensor) -> torch.Tensor | None:
        """Energies (M,) of candidates (M, A) under no_grad, the hidden layers written into the
        workspace's buffers (or by ``fused_linear``), in autocast's dtype when it is on (the first
        layer, a product over the few action dimensions, and the last sum in float32, as in
        ``_rest``); None when the buffers would exceed ``WORKSPACE_LIMIT_BYTES``."""
        dtype = _evaluation_dtype(flat)
        first = self.net[0]
        rows, width = flat.shape[0], first.out_features
        buffers = self._workspace.buffers(rows, width, dtype, flat.device)
        if buffers is None:
            return None
        sixteen_bit = dtype != first.weight.dtype
        # the float32 buffer of the first layer and of the last layer's input
        full = self._workspace.buffers(rows, width, torch.float32, flat.device) if sixteen_bit else buffers
        if full is None:
            return None
        full = full[0]
        device, cast = flat.device.type, self._workspace.cast
        layers = list(self.net)
        # autocast off for the hand-cast layers; nothing entered on the float32 path
        with torch.autocast(device, enabled=False) if torch.is_autocast_enabled(device) else nullcontext():
            part, weight = state_part.to(first.weight.dtype), first.weight[:, self.state_dim :].t()
            if part.shape[0] == 1:
                torch.addmm(part, flat.to(weight.dtype), weight, out=full)
            else:
                torch.mm(flat.to(weight.dtype), weight, out=full)
                full.view(part.shape[0], -1, width).add_(part.unsqueeze(1))
            hidden = F.leaky_relu(full, layers[1].negative_slope, inplace=True)
            inner = range(2, len(layers) - 1, 2)
            if sixteen_bit and len(inner) > 0:
                hidden = buffers[0].copy_(full)
            fused = fused_linear(hidden)
            for position in inner:
                layer, slope = layers[position], layers[position + 1].negative_slope
                bias = cast(layer.bias, dtype)
                if fused is not None:  # the fused kernel writes a new output: it takes no out=
                    weight = self._workspace.packed(layer.weight, rows)
                    hidden = fused(hidden, weight, bias, "leaky_relu", [slope], "")
                else:
                    weight = cast(layer.weight, dtype)
                    out = buffers[position // 2 % 2]
                    hidden = F.leaky_relu(torch.addmm(bias, hidden, weight.t(), out=out), slope, inplace=True)
            last = layers[-1]
            if hidden.dtype != last.weight.dtype:
                hidden = full.copy_(hidden)
            return F.linear(hidden, last.weight, last.bias).view(-1)

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S).

        With gradients (training) the first layer takes concat(s, a) in one product, which its
        backward runs faster than the split's broadcast (and rounds as the MLP always has)."""
        if not torch.is_grad_enabled():
            return self.action_energies(self.state_part(state), actions)
        batch, count = actions.shape[:2]
        expanded = state.unsqueeze(1).expand(batch, count, state.shape[-1])
        pairs = torch.cat((expanded, actions), dim=-1).view(batch * count, -1)
        return self._rest(self.net[0](pairs)).view(batch, count)

    def _rest(self, hidden: torch.Tensor) -> torch.Tensor:
        """The layers after the first on its output (M, H): energies (M, 1)."""
        last = len(self.net) - 1
        for position, module in enumerate(islice(self.net, 1, None), start=1):
            if position == last:
                hidden = _full_precision_linear(module, hidden)
            elif isinstance(module, nn.LeakyReLU):
                # In place: no gradient needs the linear layer's output, and autograd can invert a
                # positive slope from the result.
                inplace = module.negative_slope > 0 or not torch.is_grad_enabled()
                hidden = F.leaky_relu(hidden, module.negative_slope, inplace=inplace)
            else:
                hidden = module(hidden)
        return hidden


class QuadraticEnergy(nn.Module):
    """E(s, a) = 1/2 sum_j exp(l_j) (a_j - mu_j(s))^2, with mu a Leaky-ReLU MLP of the state and one
    learned log-precision l_j per action dimension.

    Its minimum mu(s) moves with the state as a network output does, where the MLP energy has to
    place a minimum through its state-action interaction; the price is a single mode per state.
    """

    def __init__(
        self,
        state_dim: int,
        action_dim: int,
        hidden_dim: int = 256,
        layers: int = 4,
        slope: float = 0.01,
        log_precision: float = 3.0,
    ):
        super().__init__()
        self.centre = leaky_relu_mlp(state_dim, action_dim, hidden_dim, layers, slope)
        self.log_precision = nn.Parameter(torch.full((action_dim,), float(log_precision)))
        self.state_dim, self.action_dim = state_dim, action_dim

    def minimum(self, state: torch.Tensor, near: torch.Tensor | None = None) -> torch.Tensor:
        """mu(s) (B, A): where E(s, .) is lowest; ``near`` (the previous step, which picks a wells
        energy's well) changes nothing, as there is one well."""
        return self.centre(state)

    def state_part(self, state: torch.Tensor) -> torch.Tensor:
        """mu(s) (B, A): all the energy needs of the state."""
        return self.minimum(state)

    def action_energies(self, state_part: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) given mu(s) (B, A) of their states."""
        offset = actions - state_part.unsqueeze(1)
        return 0.5 * (self.log_precision.exp() * offset.square()).sum(dim=-1)

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S)."""
        return self.action_energies(self.state_part(state), actions)
