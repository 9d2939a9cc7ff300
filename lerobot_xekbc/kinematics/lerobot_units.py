"""The one place where chain angles (rad, URDF convention) become LeRobot motor values and back.

``degrees`` and ``radians`` count from each arm motor's zero (the chain angle at which the
calibrated motor reads 0: the middle of its range, which is the SO-101 URDF's zero);
``range_m100_100`` maps the joint limits onto -100..100 as LeRobot maps a calibrated range. The
gripper value is the fraction of the gripper's opening (0 closed, 1 open) on its closed..open range.
"""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.kinematics.lerobot_spec import LeRobotSpec


def _zero(spec: LeRobotSpec) -> np.ndarray:
    return np.zeros(len(spec.joints)) if spec.zero is None else np.asarray(spec.zero, float)


def arm_to_lerobot(
    q: np.ndarray, spec: LeRobotSpec, order: list[int], lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """(T, arm motors) LeRobot values of chain angles ``q`` (T, dof); ``order`` indexes each arm
    motor's joint in the chain, ``lower``/``upper`` are the chain's limits (rad)."""
    q = np.asarray(q, float)[:, order]
    if spec.units == "range_m100_100":
        lo, hi = np.asarray(lower, float)[order], np.asarray(upper, float)[order]
        return 200.0 * (q - lo) / (hi - lo) - 100.0
    relative = q - _zero(spec)
    return np.degrees(relative) if spec.units == "degrees" else relative


def arm_from_lerobot(
    values: np.ndarray, spec: LeRobotSpec, order: list[int], lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """(T, dof) chain angles of LeRobot arm values (T, arm motors): the inverse of :func:`arm_to_lerobot`."""
    values = np.asarray(values, float)
    if spec.units == "range_m100_100":
        lo, hi = np.asarray(lower, float)[order], np.asarray(upper, float)[order]
        chain_order = lo + (values + 100.0) * (hi - lo) / 200.0
    else:
        relative = np.radians(values) if spec.units == "degrees" else values
        chain_order = relative + _zero(spec)
    q = np.zeros_like(chain_order)
    q[:, order] = chain_order
    return q


def gripper_value(opening: np.ndarray | None, spec: LeRobotSpec, frames: int) -> np.ndarray:
    """(frames,) gripper motor values: ``opening`` (0 closed .. 1 open, per frame) on the gripper's
    range, or ``gripper_rest`` on every frame when there is no opening (no hand keypoints)."""
    if opening is None:
        return np.full(frames, spec.gripper_rest)
    opening = np.clip(np.asarray(opening, float), 0.0, 1.0)
    return spec.gripper_closed + opening * (spec.gripper_open - spec.gripper_closed)


def lerobot_values(
    q: np.ndarray,
    spec: LeRobotSpec,
    order: list[int],
    lower: np.ndarray,
    upper: np.ndarray,
    opening: np.ndarray | None = None,
) -> np.ndarray:
    """(T, motors) every motor's value in LeRobot's order and units, the gripper's from ``opening``."""
    arm = arm_to_lerobot(q, spec, order, lower, upper)
    out = np.zeros((len(arm), len(spec.motors)))
    arm_columns = [i for i, m in enumerate(spec.motors) if m != spec.gripper]
    out[:, arm_columns] = arm
    if spec.gripper is not None:
        out[:, spec.motors.index(spec.gripper)] = gripper_value(opening, spec, len(arm))
    return out
