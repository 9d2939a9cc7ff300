"""The trajectory IMK's vectorised numerics against their definitions: the feasible projection
against the frame-by-frame clip, the rotation log against SciPy's, and the batched tip kinematics
against Pinocchio's own frame placement and Jacobian."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.trajectory.solver import project_into_limits, storable_step
from lerobot_xekbc.kinematics.trajectory.state import ChainKinematics, rotation_log


def frame_by_frame(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    out = np.clip(q, lower, upper)
    for t in range(1, len(out)):
        out[t] = np.clip(
            out[t], np.maximum(out[t - 1] - max_step, lower), np.minimum(out[t - 1] + max_step, upper)
        )
    return out


def test_projection_equals_the_frame_by_frame_clip() -> None:
    rng = np.random.default_rng(0)
    walked = 0
    for _ in range(400):
        frames, dof = int(rng.integers(1, 80)), int(rng.integers(1, 8))
        lower, upper = -rng.random(dof) - 0.1, rng.random(dof) + 0.1
        q = np.cumsum(rng.normal(0.0, rng.choice([0.01, 0.1, 0.5]), (frames, dof)), axis=0)
        if rng.random() < 0.4:
            q[rng.integers(0, frames)] += rng.normal(0.0, 2.0, dof)  # a jump the step limit must spread
        max_step = rng.random(dof) * rng.choice([0.02, 0.2, 1.0])
        expected = frame_by_frame(q.copy(), lower, upper, max_step)
        np.testing.assert_array_equal(project_into_limits(q.copy(), lower, upper, max_step), expected)
        walked += int(not np.array_equal(expected, np.clip(q, lower, upper)))
        assert (np.abs(np.diff(expected, axis=0)) <= max_step + 1e-12).all()
    assert walked > 100  # most draws needed the step limit, not only the position clip


def stored(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, units: str) -> np.ndarray:
    """``q`` (rad) after a dataset stores it as float32 in ``units`` and reads it back."""
    if units == "degrees":
        return np.radians(np.degrees(q).astype(np.float32).astype(float))
    if units == "range_m100_100":
        values = (200.0 * (q - lower) / (upper - lower) - 100.0).astype(np.float32).astype(float)
        return lower + (values + 100.0) * (upper - lower) / 200.0
    return q.astype(np.float32).astype(float)


@pytest.mark.parametrize("units", ["rad", "degrees", "range_m100_100"])
def test_a_motion_at_its_speed_limit_stays_within_it_once_stored_as_float32(units: str) -> None:
    """Steps at the limit in float64 can round past it in float32; the storable step leaves room."""
    rng = np.random.default_rng(1)
    lower, upper = np.array([-2.9, -2.0, -3.05]), np.array([2.9, 2.3, 3.05])
    max_step = np.array([1.71, 1.13, 3.14]) / 60.0  # rad per frame of a 60 fps capture
    q = 2.8 * np.sin(np.cumsum(rng.normal(0.0, 0.1, (2000, 3)), axis=0))  # often faster than the limit
    over = {}
    for name, step in (("plain", max_step), ("storable", storable_step(max_step, q, lower, upper))):
        motion = project_into_limits(q.copy(), lower, upper, step)
        assert (np.abs(np.diff(motion, axis=0)) <= max_step + 1e-12).all()  # within it in float64
        over[name] = int((np.abs(np.diff(stored(motion, lower, upper, units), axis=0)) > max_step).sum())
    assert over["plain"] > 0  # the premise: float32 rounding alone breaks the plain limit
    assert over["storable"] == 0


@pytest.mark.parametrize("degrees", [(0.0, 1e-5), (0.0, 30.0), (30.0, 149.9), (149.9, 150.1), (150.1, 180.0)])
def test_rotation_log_equals_scipys(degrees: tuple[float, float]) -> None:
    rng = np.random.default_rng(1)
    axes = rng.normal(size=(500, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.radians(rng.uniform(*degrees, size=(500, 1)))
    matrices = Rotation.from_rotvec(axes * angles).as_matrix()
    ours, theirs = Rotation.from_rotvec(rotation_log(matrices)), Rotation.from_matrix(matrices)
    assert (
        np.abs((ours * theirs.inv()).magnitude()).max() < 1e-9
    )  # the same rotation (a vector's sign is free at 180)
    np.testing.assert_allclose(np.linalg.norm(rotation_log(matrices), axis=1), angles[:, 0], atol=1e-9)


def test_batched_tip_kinematics_equal_pinocchios_frame_by_frame() -> None:
    card = load_card("amir")
    model, tip = card.model.pinocchio_model, card.model.tip_frame_id
    q = np.random.default_rng(2).uniform(card.model.lower, card.model.upper, (40, card.model.dof))
    positions, rotations, jacobians = ChainKinematics(model, tip).evaluate(q)
    data = model.createData()
    for t, q_t in enumerate(q):
        pin.framesForwardKinematics(model, data, q_t)
        np.testing.assert_allclose(positions[t], data.oMf[tip].translation, atol=1e-12)
        np.testing.assert_allclose(rotations[t], data.oMf[tip].rotation, atol=1e-12)
        expected = pin.computeFrameJacobian(model, data, q_t, tip, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jacobians[t], expected, atol=1e-12)
    empty = ChainKinematics(model, tip).evaluate(np.zeros((0, card.model.dof)))
    assert [a.shape for a in empty] == [(0, 3), (0, 3, 3), (0, 6, card.model.dof)]
