"""The terms of the trajectory imitation-kinematics objective, one small object each.

Every term sees the same :class:`TrajectoryState` (the joint trajectory, the episode's placement of
the target path, and the chain's kinematics at those joints), returns its residuals for the cost,
and adds its Gauss-Newton contribution to the :class:`NormalEquations`. The pose and joint terms
are the paper's two targets (eqs. 21-22); the smoothness terms make the 300 answers one motion; the
limit terms are penalties that keep the solution inside the robot's position and speed limits (a
final projection makes them exact, see ``solver.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.collision import CollisionModel
from lerobot_xekbc.kinematics.trajectory.normal_equations import NormalEquations
from lerobot_xekbc.kinematics.trajectory.state import TrajectoryState


@dataclass(frozen=True)
class PoseCost:
    """Weighted distance of the tip to the placed pose target x'(t) = c + s (x(t) - c) + o (eq. 21).

    ``position_weight`` per metre, ``rotation_weights`` (T, 3, 3) the per-frame weighting of the
    rotation error (which keeps only part of the roll about the tool axis)."""

    positions: np.ndarray  # (T, 3) target positions, world frame
    rotations: np.ndarray  # (T, 3, 3) target rotations, world frame
    position_weight: float
    rotation_weights: np.ndarray  # (T, 3, 3)

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        placed = state.placement.apply(self.positions)
        position_error = self.position_weight * (placed - state.positions)
        rotation_error = np.einsum("tij,tj->ti", self.rotation_weights, state.rotation_errors(self.rotations))
        return np.concatenate((position_error, rotation_error), axis=1)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        residual = self.residuals(state)
        jacobian = np.empty_like(state.jacobians)
        jacobian[:, :3] = -self.position_weight * state.jacobians[:, :3]
        jacobian[:, 3:] = -np.einsum("tij,tjn->tin", self.rotation_weights, state.jacobians[:, 3:])
        extra = None
        if state.placement.size:
            extra = np.zeros((state.frames, 6, state.placement.size))
            extra[:, :3] = self.position_weight * state.placement.jacobian(self.positions)
        equations.add_frame_terms(jacobian, residual, extra)


@dataclass(frozen=True)
class JointTargetCost:
    """sqrt(w) (q_j(t) - q_target_j(t)) on the joints that copy a human joint (eq. 22, mask of eq. 10)."""

    q_target: np.ndarray  # (T, n)
    weights: np.ndarray  # (n,), 0 on the zero-masked joints

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        return np.sqrt(self.weights) * (state.q - self.q_target)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        weights = np.broadcast_to(self.weights, state.q.shape)
        equations.add_joint_diagonal(weights, state.q - self.q_target)


@dataclass(frozen=True)
class PostureCost:
    """A faint pull of the zero-masked joints toward a rest posture, so that the motion the pose
    leaves undetermined has one answer."""

    rest: np.ndarray  # (n,)
    weights: np.ndarray  # (n,)

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        return np.sqrt(self.weights) * (state.q - self.rest)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        equations.add_joint_diagonal(np.broadcast_to(self.weights, state.q.shape), state.q - self.rest)


_STENCILS = {1: (-1.0, 1.0), 2: (1.0, -2.0, 1.0)}


@dataclass(frozen=True)
class SmoothnessCost:
    """sqrt(w) times the joint velocity (order 1, rad/s) or acceleration (order 2, rad/s^2)."""

    order: int
    weight: float
    dt: float

    def _differences(self, q: np.ndarray) -> np.ndarray:
        return np.diff(q, n=self.order, axis=0) / self.dt**self.order

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        return np.sqrt(self.weight) * self._differences(state.q)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        scale = 1.0 / self.dt**self.order
        coefficients = tuple(scale * c for c in _STENCILS[self.order])
        differences = self._differences(state.q)
        equations.add_stencil(coefficients, np.full(differences.shape, self.weight), differences)


@dataclass(frozen=True)
class ConfigurationLimit:
    """A stiff penalty on joint positions beyond their limits, shrunk by ``margin`` (rad)."""

    lower: np.ndarray
    upper: np.ndarray
    weight: float
    margin: float

    def _excess(self, q: np.ndarray) -> np.ndarray:
        lower, upper = self.lower + self.margin, self.upper - self.margin
        return q - np.clip(q, np.minimum(lower, upper), np.maximum(lower, upper))

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        return np.sqrt(self.weight) * self._excess(state.q)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        excess = self._excess(state.q)
        equations.add_joint_diagonal(np.where(excess != 0.0, self.weight, 0.0), excess)


@dataclass(frozen=True)
class VelocityLimit:
    """A stiff penalty on joint steps beyond ``fraction`` of the speed limit times dt."""

    velocity: np.ndarray  # (n,) rad/s
    dt: float
    weight: float
    fraction: float = 0.97

    def _excess(self, q: np.ndarray) -> np.ndarray:
        bound = self.fraction * self.velocity * self.dt
        steps = np.diff(q, axis=0)
        return steps - np.clip(steps, -bound, bound)

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        return np.sqrt(self.weight) * self._excess(state.q)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        excess = self._excess(state.q)
        equations.add_stencil((-1.0, 1.0), np.where(excess != 0.0, self.weight, 0.0), excess)


@dataclass(frozen=True)
class PlacementPrior:
    """Keeps the target path where the scaling put it unless the robot cannot draw it there.

    Moving the whole path by o (from where the reach rule put it) costs ``offset_weight`` |o|^2 on every frame, and scaling it by s
    costs ``scale_weight`` ((s - 1) r)^2 on every frame, r the path's RMS radius: with both weights
    equal to the pose's position weight, the path moves only where that buys more than the same
    displacement of every point would cost."""

    offset_weight: float
    scale_weight: float
    frames: int
    radius: float
    reference_offset: np.ndarray  # (3,) where the reach rule put the path (world frame)
    reference_scale: float = 1.0  # and how it scaled it

    def _roots(self) -> np.ndarray:
        return np.sqrt(
            self.frames * np.array([self.scale_weight * self.radius**2] + [self.offset_weight] * 3)
        )

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        placement = state.placement
        if not placement.size:
            return np.zeros(0)
        return self._roots() * np.concatenate(
            ([placement.scale - self.reference_scale], placement.offset - self.reference_offset)
        )

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        if not state.placement.size:
            return
        equations.add_extra_terms(np.diag(self._roots()), self.residuals(state))


@dataclass(frozen=True)
class CollisionCost:
    """A stiff penalty sqrt(w) (margin - d) on every checked pair (self or floor) closer than
    ``margin``, on the given frames (the active set: computing distances on every frame of every
    iteration would cost more than the rest of the solve)."""

    model: CollisionModel
    weight: float
    margin: float
    frames: np.ndarray  # frame indices

    def residuals(self, state: TrajectoryState) -> np.ndarray:
        d = np.array([self.model.distances(state.q[t]) for t in self.frames]).reshape(len(self.frames), -1)
        return np.sqrt(self.weight) * np.maximum(self.margin - d, 0.0)

    def add_to(self, equations: NormalEquations, state: TrajectoryState) -> None:
        dof = state.q.shape[1]
        blocks = np.zeros((state.frames, dof, dof))
        gradients = np.zeros((state.frames, dof))
        for t in self.frames:
            distances, rows = self.model.active_rows(state.q[t], self.margin)
            if distances.size:
                # residual r = sqrt(w) (margin - d), dr/dq = -sqrt(w) grad d
                blocks[t] = self.weight * rows.T @ rows
                gradients[t] = -self.weight * rows.T @ (self.margin - distances)
        equations.add_frame_blocks(blocks, gradients)
