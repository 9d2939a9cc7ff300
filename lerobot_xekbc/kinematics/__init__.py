"""Robot and human arm kinematics on Pinocchio, and the joint matrix of paper §3.3.2."""

from lerobot_xekbc.kinematics.alignment import Alignment, align, best_real_rows, insertion_candidates
from lerobot_xekbc.kinematics.cards import RobotCard, list_cards, load_card, read_card
from lerobot_xekbc.kinematics.derive import classify_axes, derive_joint_matrix, explicit_joint_matrix
from lerobot_xekbc.kinematics.human_arm import (
    HUMAN_JOINTS_5DOF,
    HUMAN_JOINTS_7DOF,
    HumanArmSpec,
    human_arm_model,
    human_arm_urdf,
)
from lerobot_xekbc.kinematics.joint_matrix import AXIS_NAMES, JointMatrix
from lerobot_xekbc.kinematics.robot_model import Pose, RobotModel

__all__ = [
    "AXIS_NAMES",
    "Alignment",
    "HUMAN_JOINTS_5DOF",
    "HUMAN_JOINTS_7DOF",
    "HumanArmSpec",
    "JointMatrix",
    "Pose",
    "RobotCard",
    "RobotModel",
    "align",
    "best_real_rows",
    "classify_axes",
    "derive_joint_matrix",
    "explicit_joint_matrix",
    "human_arm_model",
    "human_arm_urdf",
    "insertion_candidates",
    "list_cards",
    "load_card",
    "read_card",
]
