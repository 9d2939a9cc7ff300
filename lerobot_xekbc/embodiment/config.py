"""Settings of the embodiment model: input layout, network, training (paper §4.2 defaults)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_xekbc.embodiment.features import POSITION_DIM, ROTATION_DIM
from lerobot_xekbc.validation import AT_LEAST_0, AT_LEAST_1, FRACTION, POSITIVE, Bound, check_fields

ABLATIONS = ("full", "no_joint_angles", "no_ee_pose", "no_joint_velocities")
# Sizes and counts at least 1; rates, spreads and weights positive or >= 0; fractions in [0, 1].
_BOUNDS = {
    "max_units": AT_LEAST_1,
    "hidden_dim": AT_LEAST_1,
    "num_layers": AT_LEAST_1,
    "leaky_relu_slope": AT_LEAST_0,
    "epochs": AT_LEAST_1,
    "batch_size": AT_LEAST_1,
    "lr": POSITIVE,
    "num_negatives": AT_LEAST_1,
    "local_negative_fraction": FRACTION,
    "local_negative_std": AT_LEAST_0,
    "swapped_pose_fraction": FRACTION,
    "energy_regularisation": AT_LEAST_0,
    "bound_margin": AT_LEAST_0,
    "min_step_bound": AT_LEAST_0,
    "seed": Bound(minimum=0, maximum=2**63 - 1),
}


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
    swapped_pose_fraction: float = 0.25
    energy_regularisation: float = 1e-4
    bound_margin: float = 0.1
    min_step_bound: float = 3.0
    seed: int = 0

    def __post_init__(self) -> None:
        """Refuse wrong types and out-of-range settings by field name (a ``ParameterError``)."""
        check_fields(self, _BOUNDS)

    @property
    def jam_dim(self) -> int:
        return self.max_units * 3

    @property
    def state_dim(self) -> int:
        return 2 * self.jam_dim

    @property
    def action_dim(self) -> int:
        return POSITION_DIM + ROTATION_DIM + self.jam_dim
