"""An energy with several quadratic wells per state: the quadratic energy's precise minimum, with as
many modes as it has wells.

E(s, a) = -log sum_k exp(w_k(s) - 1/2 sum_j exp(l_j) (a_j - mu_kj(s))^2), with the centres mu_k(s)
and the log-weights w_k(s) (log-softmax over k) outputs of one Leaky-ReLU MLP of the state and one
learned log-precision l_j per action dimension shared by the wells. Where the demonstrations leave a
state two ways, InfoNCE puts a well on each; where they leave it one way, the wells' weights or
centres merge.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from lerobot_xekbc.ebm.energy import leaky_relu_mlp


class WellsEnergy(nn.Module):
    """A mixture of ``modes`` quadratic wells over the action, placed and weighted by an MLP of the state."""

    def __init__(
        self,
        state_dim: int,
        action_dim: int,
        modes: int = 2,
        hidden_dim: int = 256,
        layers: int = 4,
        slope: float = 0.01,
        log_precision: float = 3.0,
    ):
        super().__init__()
        if modes < 1:
            raise ValueError(f"a wells energy needs at least one well, got {modes}")
        self.trunk = leaky_relu_mlp(state_dim, modes * (action_dim + 1), hidden_dim, layers, slope)
        self.log_precision = nn.Parameter(torch.full((action_dim,), float(log_precision)))
        self.state_dim, self.action_dim, self.modes = state_dim, action_dim, modes

    def state_part(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The wells' centres (B, K, A) and log-weights (B, K) of each state."""
        out = self.trunk(state)
        centres = out[..., : self.modes * self.action_dim].reshape(
            *out.shape[:-1], self.modes, self.action_dim
        )
        return centres, F.log_softmax(out[..., self.modes * self.action_dim :], dim=-1)

    def action_energies(
        self, state_part: tuple[torch.Tensor, torch.Tensor], actions: torch.Tensor
    ) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) given their states' wells."""
        return -self.well_scores(state_part, actions).logsumexp(dim=-1)

    def well_scores(
        self, state_part: tuple[torch.Tensor, torch.Tensor], actions: torch.Tensor
    ) -> torch.Tensor:
        """(B, N, K): w_k - 1/2 sum_j exp(l_j) (a_j - mu_kj)^2 of every candidate in every well."""
        centres, log_weights = state_part
        offset = actions.unsqueeze(2) - centres.unsqueeze(1)
        return log_weights.unsqueeze(1) - 0.5 * (self.log_precision.exp() * offset.square()).sum(dim=-1)

    def forward(self, state: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N candidate actions (B, N, A) for each state (B, S)."""
        return self.action_energies(self.state_part(state), actions)

    def minimum(self, state: torch.Tensor, near: torch.Tensor | None = None) -> torch.Tensor:
        """A well's centre (B, A): the heaviest well's, or with ``near`` (B, A) (the step taken at the
        previous frame) the well that step belongs to most, so that a motion keeps to its mode."""
        centres, log_weights = self.state_part(state)
        if near is None:
            chosen = log_weights.argmax(dim=-1)
        else:
            chosen = self.well_scores((centres, log_weights), near.unsqueeze(1))[:, 0].argmax(dim=-1)
        return centres[torch.arange(centres.shape[0], device=centres.device), chosen]
