"""The dataset schema: LeRobot's state and action, plus the retargeting columns under ``xekbc.``.

``observation.state`` = q_t and ``action`` = q_{t+1} (absolute joint positions, URDF joint names),
so LeRobot's own policies train on the same data; ``observation.xekbc_previous_state`` = q_(t-k)
(k the build's ``velocity_frames``, 1 by default; the episode's q_0 before its k-th frame) gives
xekbc_ibc its velocity without LeRobot's slower two-frame window. For a card with a ``[lerobot]`` table they are
the robot's own ``<motor>.pos`` values in LeRobot's motor order and units (the gripper's from the
demonstrator's hand), so that LeRobot's robot class replays them; the radian values stay in
``xekbc.q_*``. Everything else the paper uses per frame sits
in columns whose names start with ``xekbc.``: LeRobot feeds only ``observation.*`` and ``action*``
keys to policies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from lerobot_xekbc.datasets import ACTION, ENVIRONMENT_STATE, EXTRA_PREFIX, PREVIOUS_STATE, STATE
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.joint_matrix import AXIS_NAMES, JointMatrix
from lerobot_xekbc.kinematics.lerobot_spec import LeRobotSpec
from lerobot_xekbc.kinematics.lerobot_units import lerobot_values
from lerobot_xekbc.retarget.result import RetargetResult

POSE_NAMES = ["x", "y", "z", "qx", "qy", "qz", "qw"]


def _vector(names: list[str]) -> dict:
    return {"dtype": "float32", "shape": (len(names),), "names": list(names)}


def dataset_features(
    result: RetargetResult,
    matrix: JointMatrix,
    environment_state: bool = False,
    lerobot: LeRobotSpec | None = None,
) -> dict[str, dict]:
    """LeRobot feature specifications for one robot's dataset.

    ``environment_state`` also stores q_t as ``observation.environment_state``: LeRobot's ACT and
    Diffusion policies refuse inputs without an image or an environment state, and for an arm
    moving alone in free space its joint state is the whole state of the scene. With ``lerobot``
    the state and action are named ``<motor>.pos`` in LeRobot's order, and the hand's opening
    (0 closed .. 1 open, the gripper's source) is kept as ``xekbc.gripper_opening``.
    """
    joints = list(result.joint_names)
    jam_names = [f"unit{u + 1}_{axis}" for u in range(matrix.units) for axis in AXIS_NAMES]
    robot_names = joints if lerobot is None else lerobot.feature_names
    features = {
        STATE: _vector(robot_names),
        ACTION: _vector(robot_names),
        PREVIOUS_STATE: _vector(robot_names),
    }
    if environment_state:
        features[ENVIRONMENT_STATE] = _vector(robot_names)
    for name in ("q_target", "q_ik", "q_jam", "q_imk"):
        features[EXTRA_PREFIX + name] = _vector(joints)
    for name in ("x_target", "x_ik", "x_jam", "x_imk"):
        features[EXTRA_PREFIX + name] = _vector(POSE_NAMES)
    features[EXTRA_PREFIX + "jam_matrix"] = _vector(jam_names)
    features[EXTRA_PREFIX + "human_q"] = _vector(list(result.human_joint_names))
    features[EXTRA_PREFIX + "human_ee"] = _vector(["x", "y", "z"])
    if lerobot is not None and lerobot.gripper is not None:
        features[EXTRA_PREFIX + "gripper_opening"] = _vector(["opening"])
    return features


def _poses(positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    quaternions = np.array([pin.Quaternion(r).coeffs() for r in rotations])  # x, y, z, w
    return np.concatenate((positions, quaternions), axis=1)


def frame_opening(opening: np.ndarray | None, frames: int) -> np.ndarray | None:
    """The hand's opening on the episode's ``frames`` (linearly resampled when a retimed episode
    has more frames than the capture); None without hand keypoints."""
    if opening is None or len(opening) == frames:
        return opening
    source = np.linspace(0.0, 1.0, len(opening))
    return np.interp(np.linspace(0.0, 1.0, frames), source, opening)


AUTO_VELOCITY_FRAMES = "auto"
VELOCITY_SPAN_S = 0.4  # what --velocity-frames auto spans: 10 frames at 25 fps, 12 at 30, 20 at 50


def velocity_frames_at(option: int | str, fps: float) -> int:
    """The frames k of ``--velocity-frames``: the number given, or for ``auto`` the frames of
    ``VELOCITY_SPAN_S`` at ``fps`` (at least 1)."""
    if option == AUTO_VELOCITY_FRAMES:
        return max(1, round(VELOCITY_SPAN_S * fps))
    if isinstance(option, bool) or not isinstance(option, int) or option < 1:
        raise XekbcError(f"--velocity-frames must be an integer >= 1 or 'auto', got {option!r}")
    return option


def earlier_frames(frames: int, lag: int) -> np.ndarray:
    """Index of the frame ``lag`` frames before each of an episode's ``frames``, its first frame
    standing in before it (as LeRobot pads a ``delta_timestamps`` window)."""
    if lag < 1:
        raise ValueError(f"velocity_frames must be >= 1, got {lag}")
    return np.maximum(np.arange(frames) - lag, 0)


def episode_columns(
    result: RetargetResult,
    matrix: JointMatrix,
    motion: str,
    environment_state: bool = False,
    lerobot: LeRobotSpec | None = None,
    order: list[int] | None = None,
    opening: np.ndarray | None = None,
    velocity_frames: int = 1,
) -> dict[str, np.ndarray]:
    """Per-frame arrays of one episode (T - 1 frames: each frame's action is the next q), the
    previous state ``velocity_frames`` frames back.

    With ``lerobot`` (and ``order``, the chain index of each arm motor's joint) the state and
    action are LeRobot motor values, the gripper's from ``opening`` (per frame, 0..1) or the
    card's resting value when it is None."""
    q = result.method(motion).q
    robot_q = q
    if lerobot is not None:
        if order is None:
            raise ValueError("episode_columns: a [lerobot] table needs the chain order of its motors")
        opening = frame_opening(opening, len(q))
        robot_q = lerobot_values(q, lerobot, order, result.lower, result.upper, opening)
    columns = {
        STATE: robot_q[:-1],
        ACTION: robot_q[1:],
        PREVIOUS_STATE: robot_q[earlier_frames(len(q) - 1, velocity_frames)],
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
        columns[ENVIRONMENT_STATE] = robot_q[:-1]
    if lerobot is not None and lerobot.gripper is not None:
        rest = (lerobot.gripper_rest - lerobot.gripper_closed) / (
            lerobot.gripper_open - lerobot.gripper_closed
        )
        held = np.full(len(q), rest) if opening is None else opening
        columns[EXTRA_PREFIX + "gripper_opening"] = held[:-1, None]
    return {key: np.ascontiguousarray(value, dtype=np.float32) for key, value in columns.items()}


# --------------------------------------------------------------------------- a pair of arms
def _arm_key(arm: str, key: str) -> str:
    """An arm's column of a pair: ``xekbc.<arm>_<name>``."""
    return f"{EXTRA_PREFIX}{arm}_{key.removeprefix(EXTRA_PREFIX)}"


_ROBOT_KEYS = (STATE, ACTION, PREVIOUS_STATE, ENVIRONMENT_STATE)


def bimanual_features(
    results: dict[str, RetargetResult],
    matrix: JointMatrix,
    environment_state: bool = False,
    lerobot: LeRobotSpec | None = None,
) -> dict[str, dict]:
    """The features of a pair of arms' dataset (``results`` per arm, left first): the state and
    action of every arm one after the other, each name ``<arm>_<name>`` as LeRobot's bimanual
    robots name theirs, and each arm's ``xekbc.`` columns as ``xekbc.<arm>_<column>``."""
    per_arm = {arm: dataset_features(r, matrix, environment_state, lerobot) for arm, r in results.items()}
    features: dict[str, dict] = {}
    for key in _ROBOT_KEYS:
        if key in next(iter(per_arm.values())):
            features[key] = _vector([f"{arm}_{n}" for arm, f in per_arm.items() for n in f[key]["names"]])
    for arm, arm_features in per_arm.items():
        for key, spec in arm_features.items():
            if key not in _ROBOT_KEYS:
                features[_arm_key(arm, key)] = spec
    return features


def bimanual_columns(columns: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """One episode of a pair of arms from each arm's :func:`episode_columns` (left first): the
    robot columns side by side, the ``xekbc.`` columns under each arm's name."""
    lengths = {arm: len(c[ACTION]) for arm, c in columns.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"the arms' episodes differ in length: {lengths}")
    out: dict[str, np.ndarray] = {}
    first = next(iter(columns.values()))
    for key in _ROBOT_KEYS:
        if key in first:
            out[key] = np.ascontiguousarray(np.concatenate([c[key] for c in columns.values()], axis=1))
    for arm, arm_columns in columns.items():
        for key, value in arm_columns.items():
            if key not in _ROBOT_KEYS:
                out[_arm_key(arm, key)] = value
    return out
