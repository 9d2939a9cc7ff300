"""The human arm fit stays continuous through the singular postures, and stays a fit.

Each planted sequence puts a known arm motion (segment directions in the torso frame) on a
standing, slightly swaying body, adds keypoint noise, and fits it with no smoothing. A joint step
is a jump when it is larger than the elbow and wrist keypoints' motion explains
(``unexplained_jumps``); a per-frame closed form alone flips shoulder pitch and humeral rotation
by up to 190 degrees between two frames of these sequences.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lerobot_xekbc.demonstration import load_demonstration
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.kinematics import HUMAN_JOINTS_5DOF, HumanArmSpec, RobotCard, human_arm_model, load_card
from lerobot_xekbc.kinematics.human_arm import HUMAN_JOINT_LIMITS
from lerobot_xekbc.kinematics.human_fit import (
    HumanArmMotion,
    explained_steps,
    fit_human_arm,
    unexplained_jumps,
)
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget.targets import robot_targets
from lerobot_xekbc.skeleton import Body25Sequence
from lerobot_xekbc.skeleton.body25 import Keypoint

FPS = 60.0
FRAMES = 240
UPPER_ARM, FOREARM = 0.30, 0.25
NOISE_M = 0.003  # keypoint noise, standard deviation per coordinate
ROBOTS = ("nao", "amir", "mh5", "lbr")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _across(direction: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The unit part of ``direction`` perpendicular to each row of ``u``."""
    return _unit(direction - np.sum(direction * u, axis=-1, keepdims=True) * u)


def _bent(u: np.ndarray, toward: np.ndarray, flexion_rad: np.ndarray) -> np.ndarray:
    """Forearm directions: the upper arm ``u`` turned by ``flexion_rad`` toward ``toward``."""
    return np.cos(flexion_rad)[:, None] * u + np.sin(flexion_rad)[:, None] * _across(toward, u)


def _there_and_back(start_deg: float, turn_deg: float) -> np.ndarray:
    """An angle (rad) easing from ``start_deg`` to ``turn_deg`` and back over the sequence."""
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, 2 * np.pi, FRAMES))
    return np.radians(start_deg + (turn_deg - start_deg) * s)


def _frontal_abduction(forward_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    a = _there_and_back(40.0, 115.0)
    b = np.radians(forward_deg)  # the plane of abduction turned forward about the vertical
    u = np.column_stack((np.sin(b) * np.sin(a), -np.cos(b) * np.sin(a), -np.cos(a)))
    return u, _bent(u, np.array([1.0, 0.0, 0.0]), np.full(FRAMES, np.radians(70.0)))


def _horizontal_sweep() -> tuple[np.ndarray, np.ndarray]:
    a = _there_and_back(30.0, 100.0)
    u = np.column_stack((np.cos(a), -np.sin(a), np.zeros(FRAMES)))
    return u, _bent(u, np.array([0.0, 0.0, 1.0]), np.full(FRAMES, np.radians(60.0)))


def _raised_overhead() -> tuple[np.ndarray, np.ndarray]:
    a, out = _there_and_back(30.0, 170.0), np.radians(5.0)
    u = np.column_stack((np.sin(a) * np.cos(out), np.full(FRAMES, -np.sin(out)), -np.cos(a) * np.cos(out)))
    return u, _bent(u, np.array([0.0, 1.0, 0.0]), np.full(FRAMES, np.radians(50.0)))


def _forward_down_arm() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(-1.0, 1.0, FRAMES)
    forward = np.sin(np.radians(60.0)) + 0.02 * np.sin(3 * s)
    u = _unit(np.column_stack((forward, np.full(FRAMES, -0.25), np.full(FRAMES, -0.5))))
    side = _across(np.array([0.0, 1.0, 0.0]), u)
    return u, side, np.cross(u, side)


def _elbow_straightens_while_rotating() -> tuple[np.ndarray, np.ndarray]:
    u, side, other = _forward_down_arm()
    s = np.linspace(-1.0, 1.0, FRAMES)
    flexion, swing = np.radians(0.5 + 39.5 * s**2), 0.75 * (s + 1.0)  # 40 deg -> 0.5 deg -> 40 deg
    plane = np.cos(swing)[:, None] * side + np.sin(swing)[:, None] * other
    return u, np.cos(flexion)[:, None] * u + np.sin(flexion)[:, None] * plane


def _elbow_locked_past_straight() -> tuple[np.ndarray, np.ndarray]:
    u, side, _ = _forward_down_arm()
    s = np.linspace(-1.0, 1.0, FRAMES)
    flexion = np.radians(-5.0 + 35.0 * s**2)  # 30 deg -> 5 deg hyperextended -> 30 deg
    return u, np.cos(flexion)[:, None] * u + np.sin(flexion)[:, None] * side


def _hanging_straight_down() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(FRAMES) / FPS
    sway_forward, sway_out = (
        0.03 + 0.02 * np.sin(2 * np.pi * 0.3 * t),
        -0.05 + 0.01 * np.cos(2 * np.pi * 0.2 * t),
    )
    u = _unit(np.column_stack((sway_forward, sway_out, -np.ones(FRAMES))))
    side = _across(np.array([1.0, 0.0, 0.0]), u)
    swing = 0.8 + 0.3 * np.sin(2 * np.pi * 0.15 * t)
    plane = np.cos(swing)[:, None] * side + np.sin(swing)[:, None] * np.cross(u, side)
    flexion = np.radians(4.0 + 2.0 * np.sin(2 * np.pi * 0.25 * t))
    return u, np.cos(flexion)[:, None] * u + np.sin(flexion)[:, None] * plane


# name -> (segment directions, largest wrist error allowed in m). The passage 8 deg in front of the
# side has no exact fit inside the elbow_roll limits: the fit cuts through, off by about the 8 deg
# it misses the pitch axis by (0.14 x 0.30 m); the hyperextended elbow is 5 deg past the elbow_yaw
# limit (0.09 x 0.25 m). The arm raised overhead is not singular for this chain: the control.
POSTURES: dict[str, tuple[Callable[[], tuple[np.ndarray, np.ndarray]], float]] = {
    "abduction through the side": (_frontal_abduction, 0.025),
    "abduction passing 8 deg in front of the side": (lambda: _frontal_abduction(8.0), 0.05),
    "horizontal sweep past the side": (_horizontal_sweep, 0.025),
    "raised overhead along the vertical": (_raised_overhead, 0.025),
    "elbow straightening while the upper arm rotates": (_elbow_straightens_while_rotating, 0.025),
    "elbow locked past straight": (_elbow_locked_past_straight, 0.035),
    "hanging straight down": (_hanging_straight_down, 0.025),
}
SINGULAR = {name for name in POSTURES if name != "raised overhead along the vertical"}


def planted_sequence(
    upper: np.ndarray, fore: np.ndarray, noise_m: float = NOISE_M, seed: int = 0
) -> Body25Sequence:
    """A standing, swaying body (from the synthetic demo) whose right arm follows the given unit
    directions (torso frame), with Gaussian noise on every keypoint."""
    body = synthesize_demo("circle", frames=len(upper), fps=FPS, jitter_m=0.0, dropped=0, seed=seed)
    keypoints = np.array(body.sequence.keypoints)
    world = body.world_from_torso
    shoulder = world[:, :3, 3]
    arm = ((Keypoint.RElbow, UPPER_ARM * upper), (Keypoint.RWrist, UPPER_ARM * upper + FOREARM * fore))
    for keypoint, point in arm:
        keypoints[:, keypoint, :3] = np.einsum("tij,tj->ti", world[:, :3, :3], point) + shoulder
    keypoints[:, Keypoint.RShoulder, :3] = shoulder
    keypoints[..., :3] += np.random.default_rng(seed).normal(0.0, noise_m, keypoints[..., :3].shape)
    return body.sequence.with_keypoints(keypoints)


def wrist_error(motion: HumanArmMotion) -> np.ndarray:
    """(T,) distance from the model's wrist to the keypoint directions laid out with the model's lengths."""
    upper, fore = _unit(motion.elbow - motion.shoulder), _unit(motion.wrist - motion.elbow)
    return np.linalg.norm(
        motion.ee_position - (motion.spec.upper_arm * upper + motion.spec.forearm * fore), axis=1
    )


@pytest.fixture(scope="module")
def cards() -> dict[str, RobotCard]:
    return {name: load_card(name) for name in ROBOTS}


@pytest.fixture(scope="module")
def fits() -> dict[str, HumanArmMotion]:
    return {name: fit_human_arm(planted_sequence(*make()), dof=5) for name, (make, _) in POSTURES.items()}


@pytest.mark.parametrize("posture", list(POSTURES))
def test_the_fit_has_no_jump_its_keypoints_do_not_explain_and_stays_a_fit(fits, posture: str) -> None:  # noqa: ANN001
    motion = fits[posture]
    assert unexplained_jumps(motion).size == 0
    assert wrist_error(motion).max() < POSTURES[posture][1]
    assert not human_arm_model(motion.spec).limit_violations(motion.q).any()
    if posture in SINGULAR:  # what was done at the singular frames is reported
        assert motion.held_frames.any()
        assert any("blended by least squares with their neighbours'" in note for note in motion.notes)


@pytest.mark.parametrize("robot", ROBOTS)
def test_no_robot_joint_target_jumps_on_the_planted_postures(fits, cards, robot: str) -> None:  # noqa: ANN001
    for posture, motion in fits.items():
        q_target = robot_targets(motion, cards[robot]).q_target
        assert unexplained_jumps(motion, q_target).size == 0, posture


def test_the_measure_flags_a_switch_to_the_other_equivalent_solution(fits) -> None:  # noqa: ANN001
    motion = fits["abduction through the side"]
    q = motion.q.copy()
    # Pitch + pi, yaw -> pi - yaw, humeral rotation + pi: the same arm, another set of angles.
    q[100, 1], q[100, 2], q[100, 3] = q[100, 1] + np.pi, np.pi - q[100, 2], q[100, 3] + np.pi
    np.testing.assert_array_equal(unexplained_jumps(motion, q), [100, 101])
    assert np.isinf(explained_steps(motion)[0]).all()


def test_the_bundled_demo_has_no_jump_in_the_fit_or_any_robot_target(cards) -> None:  # noqa: ANN001
    motion = load_demonstration(bundled_demo()).motion
    assert unexplained_jumps(motion).size == 0
    for robot in ROBOTS:
        assert unexplained_jumps(motion, robot_targets(motion, cards[robot]).q_target).size == 0, robot


def test_a_frame_exactly_on_the_pitch_axis_takes_its_neighbours_pitch() -> None:
    upper, fore = _frontal_abduction()
    sequence = planted_sequence(upper, fore, noise_m=0.0)
    motion = fit_human_arm(sequence, dof=5)
    at_pole = int(np.argmin(np.abs(np.degrees(np.arccos(np.clip(-upper[:, 1], -1, 1))))))
    assert motion.held_frames[at_pole]
    # In the frontal plane the pitch that fits is the same on both sides of the pitch axis.
    np.testing.assert_allclose(motion.q[:, 1], np.pi / 2, atol=1e-6)
    assert wrist_error(motion).max() < 1e-6


def _chain_directions(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Upper-arm and forearm directions of the arm model (its URDF, through Pinocchio) at angles q."""
    model = human_arm_model(HumanArmSpec(UPPER_ARM, FOREARM))
    origins = np.array([model.joint_origins(qt) for qt in q])
    return _unit(origins[:, 3] - origins[:, 0]), _unit(origins[:, 5] - origins[:, 3])


_LIMITS = np.array([HUMAN_JOINT_LIMITS[name] for name in HUMAN_JOINTS_5DOF[1:]])


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    start=st.tuples(*(st.floats(float(low), float(high)) for low, high in _LIMITS)),
    end=st.tuples(*(st.floats(float(low), float(high)) for low, high in _LIMITS)),
    noise_m=st.sampled_from([0.0, 0.002, 0.005]),
    seed=st.integers(0, 2**16),
)
# Through the pitch axis and ending 10 deg past it: no anchor frame on the far side.
@example(start=(1.0, -1.25, 0.0, 0.0), end=(-1.0, -1.75, 2.0, 2.0), noise_m=0.0, seed=0)
def test_any_motion_inside_the_limits_fits_without_a_jump(start, end, noise_m, seed) -> None:  # noqa: ANN001
    ease = (0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, 120)))[:, None]
    q = np.column_stack((np.zeros(120), (1 - ease) * np.array(start) + ease * np.array(end)))
    motion = fit_human_arm(planted_sequence(*_chain_directions(q), noise_m=noise_m, seed=seed), dof=5)
    assert unexplained_jumps(motion).size == 0
