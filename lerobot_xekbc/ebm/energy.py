"""E(s, a) = MLP(dim_hid, Layers) with Leaky ReLU (eq. 32)."""

from __future__ import annotations

import torch
from torch import nn


class EnergyMLP(nn.Module):
    """Scalar energy of state-action pairs; lower means more compatible."""

    def __init__(self, state_dim: int, action_dim: int, hidden_dim: int = 256, layers: int = 4, slope: float = 0.01):
        super().__init__()
        if layers < 1 or hidden_dim < 1:
            raise ValueError(f"the energy MLP needs at least one hidden layer of width >= 1, got {layers} x {hidden_dim}")
        blocks: list[nn.Module] = []
        width = state_dim + action_dim
        for _ in range(layers):
            blocks += [nn.Linear(width, hidden_dim), nn.LeakyReLU(slope)]
            width = hidden_dim
        blocks.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*blocks)
        self.state_dim, self.action_dim = state_dim, action_dim

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S)."""
        batch, count = actions.shape[:2]
        expanded = state.unsqueeze(1).expand(batch, count, state.shape[-1])
        return self.net(torch.cat((expanded, actions), dim=-1)).squeeze(-1)
