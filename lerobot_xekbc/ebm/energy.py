"""Energies E(s, a) over state-action pairs: the paper's MLP (eq. 32) and a quadratic well around an MLP of the state."""

from __future__ import annotations

import torch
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


class EnergyMLP(nn.Module):
    """Scalar energy of state-action pairs; lower means more compatible."""

    def __init__(
        self, state_dim: int, action_dim: int, hidden_dim: int = 256, layers: int = 4, slope: float = 0.01
    ):
        super().__init__()
        self.net = leaky_relu_mlp(state_dim + action_dim, 1, hidden_dim, layers, slope)
        self.state_dim, self.action_dim = state_dim, action_dim

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S)."""
        batch, count = actions.shape[:2]
        expanded = state.unsqueeze(1).expand(batch, count, state.shape[-1])
        return self.net(torch.cat((expanded, actions), dim=-1)).squeeze(-1)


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

    def minimum(self, state: torch.Tensor) -> torch.Tensor:
        """mu(s) (B, A): where E(s, .) is lowest."""
        return self.centre(state)

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S)."""
        offset = actions - self.centre(state).unsqueeze(1)
        return 0.5 * (self.log_precision.exp() * offset.square()).sum(dim=-1)
