"""The robot's targets from the demonstrator's motion (paper §3.3.1-3.3.2).

Pose target: the human tip position relative to the shoulder, scaled by d_r / d_h (eq. 2), turned
so that the human's forward direction is the robot's (the way its arm points at q = 0, or the card's
``forward``), placed at the robot's shoulder (the origin of the last joint of its first joint unit),
with the human forearm axis mapped onto the robot's tool axis. d is eq. (1) over the links from the
shoulder to the tip, for the human and the robot alike. Joint target: the human angles carried through the
aligned joint matrices, zero-masked where the robot has no counterpart (eq. 10), with the sign of
each angle following the directions of the two joint axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from lerobot_xekbc.kinematics.alignment import Alignment, align
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.derive import derive_joint_matrix
from lerobot_xekbc.kinematics.human_arm import human_arm_model
from lerobot_xekbc.kinematics.human_fit import HumanArmMotion
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix
from lerobot_xekbc.kinematics.robot_model import RobotModel

HUMAN_TOOL_AXIS = np.array([1.0, 0.0, 0.0])  # the forearm (and hand) of the human model lie along tip x


@dataclass(frozen=True)
class RobotTargets:
    """Per-frame pose and joint targets of one robot, and how they were made."""

    positions: np.ndarray  # (T, 3) x_target position in the robot base frame
    rotations: np.ndarray  # (T, 3, 3) x_target orientation in the robot base frame
    q_target: np.ndarray  # (T, dof) joint target, 0 where masked
    mask: np.ndarray  # (dof,) True where the robot joint copies a human joint
    alignment: Alignment
    scale: float  # d_r / d_h
    shoulder: np.ndarray  # (3,) robot shoulder point in the base frame
    heading: np.ndarray  # (3, 3) rotation from the human torso frame to the robot base frame
    tool_axis: np.ndarray  # (3,) robot tool axis in its tip frame
    signs: np.ndarray  # (dof,) +-1 applied to the copied angles


def joint_axis_signs(model: RobotModel, matrix: JointMatrix) -> np.ndarray:
    """+1 or -1 per joint: the sign of its axis along its axis class at q = 0."""
    axes = model.joint_axes(np.zeros(model.dof))
    return np.array([1.0 if axes[j, col] >= 0 else -1.0 for j, (_, col) in enumerate(matrix.slots)])


def shoulder_joint(matrix: JointMatrix) -> int:
    """Index of the last joint of the first joint unit: the arm's shoulder."""
    return max(j for j, (unit, _) in enumerate(matrix.slots) if unit == matrix.slots[0][0])


def robot_shoulder(model: RobotModel, matrix: JointMatrix) -> np.ndarray:
    """Origin (base frame, q = 0) of the shoulder joint."""
    return model.joint_origins(np.zeros(model.dof))[shoulder_joint(matrix)].copy()


def arm_length(model: RobotModel, matrix: JointMatrix) -> float:
    """d of eq. (1) over the links from the shoulder joint to the tip."""
    return float(model.link_lengths[shoulder_joint(matrix) :].sum())


def forward_heading(model: RobotModel, matrix: JointMatrix, forward: np.ndarray | None = None) -> np.ndarray:
    """Rotation about z taking the human's forward (x) onto the robot's forward direction: the
    horizontal direction from the shoulder to the tip at q = 0 unless ``forward`` is given (+x when
    the arm is vertical at q = 0)."""
    if forward is None:
        forward = model.joint_origins(np.zeros(model.dof))[-1] - robot_shoulder(model, matrix)
    horizontal = np.array([forward[0], forward[1], 0.0])
    if np.linalg.norm(horizontal) < 1e-6 * max(np.linalg.norm(forward), 1e-12):
        return np.eye(3)
    angle = float(np.arctan2(horizontal[1], horizontal[0]))
    return pin.exp3(np.array([0.0, 0.0, angle]))


def tool_axis(model: RobotModel) -> np.ndarray:
    """Direction, in the tip frame, of the last non-zero link at q = 0 (the way the tool points)."""
    q0 = np.zeros(model.dof)
    origins = model.joint_origins(q0)
    rotation = model.fk(q0).rotation
    for i in range(len(origins) - 1, 0, -1):
        link = origins[i] - origins[i - 1]
        if np.linalg.norm(link) > 1e-6:
            return rotation.T @ (link / np.linalg.norm(link))
    return np.array([1.0, 0.0, 0.0])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a onto unit vector b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perpendicular = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return pin.exp3(np.pi * perpendicular / np.linalg.norm(perpendicular))
    return pin.exp3(axis / s * np.arctan2(s, c))


def robot_targets(motion: HumanArmMotion, card: RobotCard, match_axis_signs: bool = True) -> RobotTargets:
    """Scale, place and map the human motion into one robot's pose and joint targets."""
    robot = card.model
    robot_K = card.K
    human = human_arm_model(motion.spec)
    human_K = derive_joint_matrix(human)
    alignment = align(human_K, robot_K)
    scale = robot.scale_constant / human.scale_constant
    shoulder = robot_shoulder(robot, robot_K)
    heading = forward_heading(robot, robot_K, None if card.forward is None else np.array(card.forward))
    axis = tool_axis(robot)
    # Robot tip rotation R_r with R_r @ axis = R_h @ x_human: R_r = H @ R_h @ M, M @ axis = x_human.
    M = rotation_between(axis, HUMAN_TOOL_AXIS)
    positions = shoulder + scale * motion.ee_position @ heading.T
    rotations = heading @ motion.ee_rotation @ M
    q_target, mask = alignment.source_to_target(motion.q)
    signs = np.ones(robot.dof)
    if match_axis_signs:
        human_signs = joint_axis_signs(human, human_K)
        robot_signs = joint_axis_signs(robot, robot_K)
        source_of = {name: i for i, name in enumerate(human_K.joint_names)}
        for j, (_, source) in enumerate(alignment.correspondence()):
            if source is not None:
                signs[j] = robot_signs[j] * human_signs[source_of[source]]
        q_target = q_target * signs
    return RobotTargets(
        positions, rotations, q_target, mask, alignment, scale, shoulder, heading, axis, signs
    )
