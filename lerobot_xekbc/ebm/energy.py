"""Energies E(s, a) over state-action pairs: the paper's MLP (eq. 32) and a quadratic well around an MLP of the state.

Both split their work into a part of the state alone (``state_part``, once per state) and a part
per candidate action (``action_energies``), so that a search over N candidates does the state's
share once rather than N times; ``forward`` is the two in a row. Without gradients the MLP's hidden
layers run from a plan kept from call to call (``search_plan``): buffers instead of layer-sized
allocations, weights cast to autocast's dtype once per change, and in bfloat16 on a CPU each hidden
layer as oneDNN's linear with its Leaky ReLU fused.
"""

from __future__ import annotations

from itertools import islice

import torch
import torch.nn.functional as F
from torch import nn

from lerobot_xekbc.ebm.search_plan import HiddenWorkspace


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


def _evaluation_dtype(like: torch.Tensor) -> torch.dtype:
    """The dtype autocast evaluates a linear layer of float32 ``like`` in, else ``like``'s own."""
    device = like.device.type
    if like.dtype == torch.float32 and torch.is_autocast_enabled(device):
        return torch.get_autocast_dtype(device)
    return like.dtype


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
        # the layers as the searches' plan reads them (a tuple: not registered as submodules again)
        self._linears = tuple(self.net[::2])
        self._slopes = tuple(float(activation.negative_slope) for activation in self.net[1::2])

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
        """Energies (M,) of candidates (M, A) under no_grad by the workspace's ``SearchPlan``, the
        hidden layers in autocast's dtype when it is on; None when its buffers would exceed the
        workspace's size limit."""
        device = flat.device
        dtype = _evaluation_dtype(flat)
        plan = self._workspace.plan(self._linears, self._slopes, self.state_dim, flat.shape[0], dtype, device)
        if plan is None:
            return None
        if not torch.is_autocast_enabled(device.type):  # nothing entered on the float32 path
            return plan.energies(state_part, flat)
        with torch.autocast(device.type, enabled=False):  # the plan casts its layers itself
            return plan.energies(state_part, flat)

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
