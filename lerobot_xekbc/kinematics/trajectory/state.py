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
        model, data, tip, placements = self.model, self.data, self.tip, self.data.oMf
        jacobian, world = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        jacobians, poses = [], []
        for q_t in q:  # one Pinocchio call and one 4x4 copy per frame: the Python side is the cost
            jacobians.append(jacobian(model, data, q_t, tip, world))
            poses.append(placements[tip].homogeneous)
        if not poses:
            return np.empty((0, 3)), np.empty((0, 3, 3)), np.empty((0, 6, q.shape[1]))
        homogeneous = np.array(poses)
        return homogeneous[:, :3, 3].copy(), homogeneous[:, :3, :3].copy(), np.array(jacobians)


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
        return rotation_log(targets @ np.transpose(self.rotations, (0, 2, 1)))


def rotation_log(rotations: np.ndarray) -> np.ndarray:
    """The rotation vectors (T, 3) of rotation matrices (T, 3, 3): theta / sin(theta) times the axial
    part of R - R^T over 2, and SciPy's conversion for the few beyond 150 degrees, where that part
    vanishes and the axis must come from the symmetric part."""
    r = rotations
    axial = 0.5 * np.stack(
        (r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]), axis=1
    )
    sine = np.linalg.norm(axial, axis=1)
    cosine = 0.5 * (np.trace(r, axis1=1, axis2=2) - 1.0)
    angle = np.arctan2(sine, cosine)
    factor = np.ones_like(angle)
    turned = sine > 1e-12
    factor[turned] = angle[turned] / sine[turned]
    out = factor[:, None] * axial
    wide = cosine < _COS_WIDE
    if wide.any():
        out[wide] = Rotation.from_matrix(r[wide]).as_rotvec()
    return out


_COS_WIDE = float(np.cos(np.radians(150.0)))
