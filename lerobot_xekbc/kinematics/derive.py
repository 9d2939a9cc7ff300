"""Derive a chain's joint matrix K from its geometry at q = 0.

Axis class: the base-frame axis (x roll, y pitch, z yaw) a joint's rotation axis lies along, sign
ignored. Grouping: consecutive joints share a unit while the new joint's axis class is not yet in
the unit and its origin lies within ``grouping_tolerance`` x d of the previous joint's axis line
(d = summed link lengths, eq. 1); otherwise a new unit starts.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.errors import JointMatrixError
from lerobot_xekbc.kinematics.joint_matrix import AXIS_NAMES, JointMatrix
from lerobot_xekbc.kinematics.robot_model import RobotModel

DEFAULT_AXIS_TOLERANCE_DEG = 10.0
DEFAULT_GROUPING_TOLERANCE = 0.12


@dataclass(frozen=True)
class AxisClass:
    """The axis class of one joint and how far its real axis is from that base axis."""

    joint: str
    column: int
    deviation_deg: float


def classify_axes(model: RobotModel, tolerance_deg: float = DEFAULT_AXIS_TOLERANCE_DEG) -> list[AxisClass]:
    """Axis class of every chain joint at q = 0; refuses axes far from x, y and z of the base."""
    classes = []
    for name, axis in zip(model.joint_names, model.joint_axes(np.zeros(model.dof)), strict=True):
        cosines = np.abs(axis) / np.linalg.norm(axis)
        column = int(np.argmax(cosines))
        deviation = float(np.degrees(np.arccos(np.clip(cosines[column], -1.0, 1.0))))
        if deviation > tolerance_deg:
            raise JointMatrixError(
                f"{model.source}: joint '{name}' turns about {np.round(axis, 4).tolist()} in the base frame at q = 0, "
                f"{deviation:.1f} deg from the nearest base axis ({AXIS_NAMES[column]}); the joint matrix needs axes "
                f"along x, y or z of '{model.base_link}' (tolerance {tolerance_deg} deg). Choose another base link or "
                f"give an explicit joint_matrix in the robot card"
            )
        classes.append(AxisClass(name, column, deviation))
    return classes


def _distance_to_line(point: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float:
    direction = direction / np.linalg.norm(direction)
    offset = point - origin
    return float(np.linalg.norm(offset - offset.dot(direction) * direction))


def derive_joint_matrix(
    model: RobotModel,
    axis_tolerance_deg: float = DEFAULT_AXIS_TOLERANCE_DEG,
    grouping_tolerance: float = DEFAULT_GROUPING_TOLERANCE,
) -> JointMatrix:
    """K of the chain from its joint axes and origins at q = 0."""
    classes = classify_axes(model, axis_tolerance_deg)
    q0 = np.zeros(model.dof)
    origins = model.joint_origins(q0)[:-1]
    axes = model.joint_axes(q0)
    reach = max(model.scale_constant, 1e-12)
    rows: list[list[int]] = [[0, 0, 0]]
    for index, axis_class in enumerate(classes):
        unit = rows[-1]
        if index > 0:
            offset = _distance_to_line(origins[index], origins[index - 1], axes[index - 1])
            if unit[axis_class.column] != 0 or offset > grouping_tolerance * reach + 1e-12:
                unit = [0, 0, 0]
                rows.append(unit)
        unit[axis_class.column] = max(unit) + 1
    return JointMatrix(np.array(rows), model.joint_names)


def explicit_joint_matrix(
    model: RobotModel,
    K: list[list[int]] | np.ndarray,
    axis_tolerance_deg: float = DEFAULT_AXIS_TOLERANCE_DEG,
) -> JointMatrix:
    """A user-given K checked against the chain: same joint count (error), same axis classes (warning)."""
    matrix = JointMatrix(np.asarray(K), model.joint_names if np.count_nonzero(K) == model.dof else ())
    if matrix.dof != model.dof:
        raise JointMatrixError(
            f"{model.source}: the explicit joint matrix {np.asarray(K).tolist()} holds {matrix.dof} joints, "
            f"the chain '{model.base_link}' -> '{model.tip_link}' has {model.dof}: {list(model.joint_names)}"
        )
    axes = model.joint_axes(np.zeros(model.dof))
    for index, (name, axis) in enumerate(zip(model.joint_names, axes, strict=True)):
        column = matrix.slots[index][1]
        cosine = abs(axis[column]) / np.linalg.norm(axis)
        deviation = float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))
        if deviation > axis_tolerance_deg:
            warnings.warn(
                f"{model.source}: the explicit joint matrix puts joint '{name}' on the {AXIS_NAMES[column]} axis, "
                f"but at q = 0 it turns about {np.round(axis, 4).tolist()} in '{model.base_link}' "
                f"({deviation:.1f} deg away); the explicit matrix is used",
                stacklevel=2,
            )
    return matrix
