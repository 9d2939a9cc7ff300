"""A joint trajectory with its tip kinematics, and the placement of the episode's target path."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Placement:
    """x' = c + s (x - c) + o: a uniform scale about the path's centre c and a rigid offset o.

    ``free`` says whether (s, o) are unknowns of the solve (4 of them) or held at (1, 0); a free
    scale never falls below ``min_scale`` (a path shrunk to a point has no shape to keep)."""

    centre: np.ndarray  # (3,)
    scale: float = 1.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    free: bool = True
    min_scale: float = 0.0

    @property
    def size(self) -> int:
        return 4 if self.free else 0

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.centre + self.scale * (points - self.centre) + self.offset

    def jacobian(self, points: np.ndarray) -> np.ndarray:
        """d apply / d (s, o): (T, 3, 4)."""
        out = np.zeros(points.shape[:-1] + (3, 4))
        out[..., 0] = points - self.centre
        out[..., 1:] = np.eye(3)
        return out

    def stepped(self, step: np.ndarray) -> Placement:
        if not self.free:
            return self
        scale = max(self.scale + float(step[0]), self.min_scale)
        return Placement(self.centre, scale, self.offset + step[1:], True, self.min_scale)


class ChainKinematics:
    """Batched tip poses and Jacobians (world frame, LOCAL_WORLD_ALIGNED) of one Pinocchio chain."""

    def __init__(self, model: pin.Model, tip_frame: int) -> None:
        self.model = model
        self.data = model.createData()
        self.tip = tip_frame

    def evaluate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (T, 3), rotations (T, 3, 3) and Jacobians (T, 6, n) of the tip."""
        frames, dof = q.shape
        positions = np.empty((frames, 3))
        rotations = np.empty((frames, 3, 3))
        jacobians = np.empty((frames, 6, dof))
        model, data, tip = self.model, self.data, self.tip
        for t in range(frames):
            jacobians[t] = pin.computeFrameJacobian(model, data, q[t], tip, pin.LOCAL_WORLD_ALIGNED)
            placement = data.oMf[tip]
            positions[t] = placement.translation
            rotations[t] = placement.rotation
        return positions, rotations, jacobians


@dataclass(frozen=True)
class TrajectoryState:
    """Joint trajectory q (T, n), placement, and the tip kinematics at q."""

    q: np.ndarray
    placement: Placement
    positions: np.ndarray
    rotations: np.ndarray
    jacobians: np.ndarray

    @classmethod
    def at(cls, kinematics: ChainKinematics, q: np.ndarray, placement: Placement) -> TrajectoryState:
        return cls(q, placement, *kinematics.evaluate(q))

    @property
    def frames(self) -> int:
        return int(self.q.shape[0])

    def rotation_errors(self, targets: np.ndarray) -> np.ndarray:
        """log(R_target R^T) per frame (T, 3), world axes."""
        return Rotation.from_matrix(targets @ np.transpose(self.rotations, (0, 2, 1))).as_rotvec()
