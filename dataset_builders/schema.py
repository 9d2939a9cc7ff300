"""The dataset schema: LeRobot's state and action, plus the retargeting columns under ``xekbc.``.

``observation.state`` = q_t and ``action`` = q_{t+1} (absolute joint positions, URDF joint names),
so LeRobot's own policies train on the same data. Everything else the paper uses per frame sits
in columns whose names start with ``xekbc.``: LeRobot feeds only ``observation.*`` and ``action*``
keys to policies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lerobot_xekbc.datasets import ACTION, ENVIRONMENT_STATE, EXTRA_PREFIX, STATE
from lerobot_xekbc.kinematics.joint_matrix import AXIS_NAMES, JointMatrix
from lerobot_xekbc.retarget.result import RetargetResult

POSE_NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw"]


def _vector(names: list[str]) -> dict:
    return {"dtype": "float32", "shape": (len(names),), "names": list(names)}


def dataset_features(
    result: RetargetResult, matrix: JointMatrix, environment_state: bool = False
) -> dict[str, dict]:
    """LeRobot feature specifications for one robot's dataset.

    ``environment_state`` also stores q_t as ``observation.environment_state``: LeRobot's ACT and
    Diffusion policies refuse inputs without an image or an environment state, and for an arm
    moving alone in free space its joint state is the whole state of the scene.
    """
    joints = list(result.joint_names)
    jam_names = [f"unit{u + 1}_{axis}" for u in range(matrix.units) for axis in AXIS_NAMES]
    features = {STATE: _vector(joints), ACTION: _vector(joints)}
    if environment_state:
        features[ENVIRONMENT_STATE] = _vector(joints)
    for name in ("q_target", "q_ik", "q_jam", "q_imk"):
        features[EXTRA_PREFIX + name] = _vector(joints)
    for name in ("x_target", "x_ik", "x_jam", "x_imk"):
        features[EXTRA_PREFIX + name] = _vector(POSE_NAMES)
    features[EXTRA_PREFIX + "jam_matrix"] = _vector(jam_names)
    features[EXTRA_PREFIX + "human_q"] = _vector(list(result.human_joint_names))
    features[EXTRA_PREFIX + "human_ee"] = _vector(["x", "y", "z"])
    return features


def _poses(positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    quaternions = np.array([pin.Quaternion(r).coeffs() for r in rotations])  # x, y, z, w
    return np.concatenate((positions, quaternions), axis=1)


def episode_columns(
    result: RetargetResult, matrix: JointMatrix, motion: str, environment_state: bool = False
) -> dict[str, np.ndarray]:
    """Per-frame arrays of one episode (T - 1 frames: each frame's action is the next q)."""
    q = result.method(motion).q
    columns = {
        STATE: q[:-1],
        ACTION: q[1:],
        EXTRA_PREFIX + "q_target": result.q_target[:-1],
        EXTRA_PREFIX + "q_ik": result.ik.q[:-1],
        EXTRA_PREFIX + "q_jam": result.jam.q[:-1],
        EXTRA_PREFIX + "q_imk": result.imk.q[:-1],
        EXTRA_PREFIX + "x_target": _poses(result.target_positions, result.target_rotations)[:-1],
        EXTRA_PREFIX + "jam_matrix": matrix.jam(q[:-1]).reshape(len(q) - 1, -1),
        EXTRA_PREFIX + "human_q": result.human_q[:-1],
        EXTRA_PREFIX + "human_ee": result.human_positions[:-1],
    }
    for name in ("ik", "jam", "imk"):
        rec = result.method(name)
        columns[EXTRA_PREFIX + f"x_{name}"] = _poses(rec.positions, rec.rotations)[:-1]
    if environment_state:
        columns[ENVIRONMENT_STATE] = q[:-1]
    return {key: np.ascontiguousarray(value, dtype=np.float32) for key, value in columns.items()}
