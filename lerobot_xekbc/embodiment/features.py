"""The embodiment model's input (paper §3.4.2, Figs. 8-9): s_t = (Q_t, Q_t - Q_(t-1)), a_t = (x_t, Q_(t+1) - Q_t).

Q is each embodiment's own joint angle matrix, zero-padded to one fixed layout of ``max_units`` x 3
so that every arm fits the same network (Fig. 9). x_t = [p_t, R_t] is the end-effector pose in the
human torso frame (x forward, y left, z up, origin at the shoulder): a robot's pose is carried back
through the same heading, shoulder and tool-axis map that made its targets, and p is divided by the
embodiment's scale constant d (eq. 1), so a robot identical to the human has the human's features.
R enters as its first two columns (a continuous 6-D encoding).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.derive import derive_joint_matrix
from lerobot_xekbc.kinematics.human_arm import human_arm_model
from lerobot_xekbc.kinematics.human_fit import HumanArmMotion
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix
from lerobot_xekbc.retarget.targets import (
    HUMAN_TOOL_AXIS,
    forward_heading,
    robot_shoulder,
    rotation_between,
    tool_axis,
)

POSITION_DIM, ROTATION_DIM = 3, 6


@dataclass(frozen=True)
class EmbodimentMotion:
    """One embodiment's motion in the model's terms: padded JAM and normalised end-effector pose."""

    name: str
    Q: np.ndarray  # (T, max_units, 3) joint angle matrix, zero-padded
    positions: np.ndarray  # (T, 3) tip relative to the shoulder, torso axes, divided by d
    rotations: np.ndarray  # (T, 3, 3) tip orientation, torso axes, human tool convention
    fps: float
    occupied: np.ndarray  # (max_units, 3) True where the embodiment has a joint

    @property
    def num_frames(self) -> int:
        return int(self.Q.shape[0])


def pad_jam(Q: np.ndarray, max_units: int, who: str) -> np.ndarray:
    """(T, units, 3) -> (T, max_units, 3) with zero rows appended."""
    units = Q.shape[-2]
    if units > max_units:
        raise XekbcError(
            f"{who} has {units} joint units, more than the embodiment model's layout of {max_units}; train the "
            f"model with --max-units {units} or more"
        )
    padded = np.zeros(Q.shape[:-2] + (max_units, 3))
    padded[..., :units, :] = Q
    return padded


def _occupied(matrix: JointMatrix, max_units: int) -> np.ndarray:
    occupied = np.zeros((max_units, 3), dtype=bool)
    occupied[: matrix.units] = matrix.K > 0
    return occupied


def human_features(
    motion: HumanArmMotion, max_units: int, fps: float, name: str = "human"
) -> EmbodimentMotion:
    """The demonstrator's fitted arm motion as model input."""
    model = human_arm_model(motion.spec)
    matrix = derive_joint_matrix(model)
    return EmbodimentMotion(
        name=name,
        Q=pad_jam(matrix.jam(motion.q), max_units, name),
        positions=np.asarray(motion.ee_position) / model.scale_constant,
        rotations=np.asarray(motion.ee_rotation),
        fps=float(fps),
        occupied=_occupied(matrix, max_units),
    )


def robot_features(
    card: RobotCard, q: np.ndarray, max_units: int, fps: float, name: str | None = None
) -> EmbodimentMotion:
    """A robot's joint trajectory q (T, dof) as model input, its pose mapped into the human's frame."""
    robot, matrix = card.model, card.K
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.dof:
        raise XekbcError(
            f"{card.name}: expected a (frames, {robot.dof}) joint trajectory {list(robot.joint_names)}, got {q.shape}"
        )
    if not np.isfinite(q).all():
        bad = int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
        raise XekbcError(f"{card.name}: joint trajectory has a non-finite value at frame {bad}")
    heading = forward_heading(robot, matrix, None if card.forward is None else np.array(card.forward))
    shoulder = robot_shoulder(robot, matrix)
    tool_map = rotation_between(tool_axis(robot), HUMAN_TOOL_AXIS)
    poses = [robot.fk(qt) for qt in q]
    positions = np.array([p.position for p in poses])
    rotations = np.array([p.rotation for p in poses])
    return EmbodimentMotion(
        name=name or card.name,
        Q=pad_jam(matrix.jam(q), max_units, card.name),
        positions=(positions - shoulder) @ heading / robot.scale_constant,
        rotations=heading.T @ rotations @ tool_map.T,
        fps=float(fps),
        occupied=_occupied(matrix, max_units),
    )


def state_action(motion: EmbodimentMotion) -> tuple[np.ndarray, np.ndarray]:
    """States (T-2, 2*U*3) and actions (T-2, 9 + U*3) for frames t = 1 .. T-2."""
    if motion.num_frames < 3:
        raise XekbcError(
            f"{motion.name}: the embodiment model needs at least 3 frames, got {motion.num_frames}"
        )
    Q = motion.Q.reshape(motion.num_frames, -1)
    current, previous, following = Q[1:-1], Q[:-2], Q[2:]
    rot6 = motion.rotations[1:-1, :, :2].transpose(0, 2, 1).reshape(-1, ROTATION_DIM)
    states = np.concatenate((current, current - previous), axis=1)
    actions = np.concatenate((motion.positions[1:-1], rot6, following - current), axis=1)
    return states, actions


def frame_times(motion: EmbodimentMotion) -> np.ndarray:
    """Time (s) of each evaluated frame t = 1 .. T-2."""
    return np.arange(1, motion.num_frames - 1) / motion.fps
