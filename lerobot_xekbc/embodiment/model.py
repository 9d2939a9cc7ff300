"""The human embodiment model: an energy E(s, a) over the embodiment features, on the shared EBM core.

Inputs are normalised per feature group with one scale each (joint angles, angle steps), taken from
the human training data, so a zero keeps meaning "no joint here" and every slot of the layout is
treated alike. The model saves, loads and pushes like a Hugging Face Hub model (config.json +
model.safetensors).
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import torch
from huggingface_hub import PyTorchModelHubMixin
from torch import nn

from lerobot_xekbc.ebm import EnergyMLP
from lerobot_xekbc.embodiment.config import ABLATIONS, EmbodimentConfig
from lerobot_xekbc.embodiment.features import POSITION_DIM, ROTATION_DIM


class EmbodimentModel(
    nn.Module, PyTorchModelHubMixin, library_name="lerobot_xekbc", tags=["x-ekbc", "embodiment-model"]
):
    """E(s_t, a_t) trained on the demonstrator; lower energy = closer to the human's body and motion."""

    def __init__(self, config: dict | None = None) -> None:
        super().__init__()
        self.config = EmbodimentConfig(**(config or {}))
        c = self.config
        self.energy = EnergyMLP(c.state_dim, c.action_dim, c.hidden_dim, c.num_layers, c.leaky_relu_slope)
        # Group scales (angles, angle steps) and the counter-example box, set by fit_normalisation.
        self.register_buffer("angle_scale", torch.ones(()))
        self.register_buffer("step_scale", torch.ones(()))
        self.register_buffer("action_low", -torch.ones(c.action_dim))
        self.register_buffer("action_high", torch.ones(c.action_dim))

    def config_dict(self) -> dict:
        return asdict(self.config)

    @torch.no_grad()
    def fit_normalisation(self, states: np.ndarray, actions: np.ndarray) -> None:
        """Scales from the training data; the box for counter-examples around its normalised actions."""
        n = self.config.jam_dim
        angles, steps = states[:, :n], np.concatenate((states[:, n:], actions[:, -n:]), axis=0)
        used_angles, used_steps = angles[angles != 0], steps[steps != 0]
        self.angle_scale.fill_(float(np.std(used_angles)) if used_angles.size else 1.0)
        self.step_scale.fill_(float(np.std(used_steps)) if used_steps.size else 1.0)
        normalised = self.normalise_actions(torch.as_tensor(actions, dtype=torch.float32))
        low, high = normalised.min(dim=0).values, normalised.max(dim=0).values
        margin = self.config.bound_margin * (high - low)
        low, high = low - margin, high + margin
        pose = slice(0, POSITION_DIM + ROTATION_DIM)
        low[pose], high[pose] = -1.0, 1.0  # p / d and the rotation columns live in [-1, 1]
        step = slice(POSITION_DIM + ROTATION_DIM, None)
        low[step] = torch.clamp(low[step], max=-self.config.min_step_bound)
        high[step] = torch.clamp(high[step], min=self.config.min_step_bound)
        self.action_low.copy_(low)
        self.action_high.copy_(high)

    def normalise_states(self, states: torch.Tensor) -> torch.Tensor:
        n = self.config.jam_dim
        return torch.cat((states[..., :n] / self.angle_scale, states[..., n:] / self.step_scale), dim=-1)

    def normalise_actions(self, actions: torch.Tensor) -> torch.Tensor:
        pose = POSITION_DIM + ROTATION_DIM
        return torch.cat((actions[..., :pose], actions[..., pose:] / self.step_scale), dim=-1)

    def forward(self, states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Energies (B, N) of N normalised candidate actions (B, N, A) for normalised states (B, S)."""
        return self.energy(states, actions)

    @torch.no_grad()
    def frame_energy(self, states: np.ndarray, actions: np.ndarray, ablation: str = "full") -> np.ndarray:
        """E(s_t, a_t) per frame (raw features in, one energy out per row)."""
        s = self.normalise_states(torch.as_tensor(states, dtype=torch.float32))
        a = self.normalise_actions(torch.as_tensor(actions, dtype=torch.float32))
        s, a = ablate(s, a, ablation, self.config.jam_dim)
        return self.energy(s, a.unsqueeze(1)).squeeze(1).double().numpy()


def ablate(
    states: torch.Tensor, actions: torch.Tensor, ablation: str, jam_dim: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Remove one kind of information by setting it to zero, the value that already means "absent" in
    the padded JAM: joint angles Q_t; the end-effector pose x_t; or both angle steps (Q_t - Q_(t-1),
    Q_(t+1) - Q_t)."""
    if ablation not in ABLATIONS:
        raise ValueError(f"unknown ablation '{ablation}'; choose one of {', '.join(ABLATIONS)}")
    states, actions = states.clone(), actions.clone()
    pose = POSITION_DIM + ROTATION_DIM
    if ablation == "no_joint_angles":
        states[..., :jam_dim] = 0.0
    elif ablation == "no_ee_pose":
        actions[..., :pose] = 0.0
    elif ablation == "no_joint_velocities":
        states[..., jam_dim:] = 0.0
        actions[..., pose:] = 0.0
    return states, actions
