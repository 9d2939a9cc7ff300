"""Retargeting a demonstration to robots: targets, imitation kinematics, metrics, figures."""

from lerobot_xekbc.kinematics.imk import IMKParams
from lerobot_xekbc.retarget.metrics import joint_error, shape_error
from lerobot_xekbc.retarget.result import METHODS, Reconstruction, RetargetResult
from lerobot_xekbc.retarget.retarget import RetargetParams, retarget
from lerobot_xekbc.retarget.targets import RobotTargets, robot_targets

__all__ = [
    "IMKParams",
    "METHODS",
    "Reconstruction",
    "RetargetParams",
    "RetargetResult",
    "RobotTargets",
    "joint_error",
    "retarget",
    "robot_targets",
    "shape_error",
]
