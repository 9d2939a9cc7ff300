"""Settings of the embodiment model: input layout, network, training (paper §4.2 defaults)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_xekbc.embodiment.features import POSITION_DIM, ROTATION_DIM

ABLATIONS = ("full", "no_joint_angles", "no_ee_pose", "no_joint_velocities")


@dataclass(frozen=True)
class EmbodimentConfig:
    """Layout, network and training settings of the embodiment model (paper §4.2 defaults)."""

    max_units: int = 4
    hidden_dim: int = 256
    num_layers: int = 8
    leaky_relu_slope: float = 0.01
    epochs: int = 500
    batch_size: int = 256
    lr: float = 1e-3
    num_negatives: int = 128
    group_negatives: bool = True
    local_negative_fraction: float = 0.5
    local_negative_std: float = 0.05
    energy_regularisation: float = 1e-4
    bound_margin: float = 0.1
    min_step_bound: float = 3.0
    seed: int = 0

    @property
    def jam_dim(self) -> int:
        return self.max_units * 3

    @property
    def state_dim(self) -> int:
        return 2 * self.jam_dim

    @property
    def action_dim(self) -> int:
        return POSITION_DIM + ROTATION_DIM + self.jam_dim
