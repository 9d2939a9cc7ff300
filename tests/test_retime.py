"""Retiming: a demonstration faster than the robot plays slower by one reported factor."""

from __future__ import annotations

import numpy as np
import pytest
from test_executable_retargeting import capture_like

from lerobot_xekbc.demonstration import DemonstrationOptions, prepare
from lerobot_xekbc.errors import ParameterError
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.retarget import RetargetParams, retarget
from lerobot_xekbc.retarget.metrics import speed_ratios
from lerobot_xekbc.retarget.retime import retime, retime_factor


def test_the_factor_is_the_worst_copied_joint_over_its_share_of_the_limit() -> None:
    fps, limit = 10.0, np.array([1.0, 2.0, 1.0])
    q = np.zeros((5, 3))
    q[:, 0] = np.arange(5) * 0.3  # 3 rad/s: 3x joint 0's limit
    q[:, 1] = np.arange(5) * 0.1  # 1 rad/s: half of joint 1's
    q[:, 2] = np.arange(5) * 1.0  # 10 rad/s, but joint 2 is free (masked)
    mask = np.array([True, True, False])
    lower, upper = -np.full(3, 10.0), np.full(3, 10.0)
    assert retime_factor(q, mask, fps, limit, lower, upper, 1.0) == pytest.approx(3.0)
    assert retime_factor(q, mask, fps, limit, lower, upper, 0.5) == pytest.approx(6.0)
    assert retime_factor(q / 10, mask, fps, limit, lower, upper, 1.0) == 1.0
    # a target past the position limit is judged where the robot can go
    assert retime_factor(q, mask, fps, limit, lower, np.full(3, 0.3), 1.0) == pytest.approx(3.0)


@pytest.fixture(scope="module")
def capture():  # noqa: ANN201
    return prepare(capture_like(seconds=4.0), DemonstrationOptions())


def test_retiming_a_motion_keeps_its_path_and_stretches_its_clock(capture) -> None:  # noqa: ANN001
    motion = capture.motion
    slow = retime(motion, 2.5)
    assert slow.fps == motion.fps
    assert slow.num_frames == int(np.ceil((motion.num_frames - 1) * 2.5)) + 1
    np.testing.assert_allclose(slow.q[0], motion.q[0])
    np.testing.assert_allclose(slow.q[-1], motion.q[-1], atol=1e-9)
    np.testing.assert_allclose(slow.ee_position[::5], motion.ee_position[::2][: len(slow.q[::5])], atol=1e-9)
    assert np.abs(np.diff(slow.q, axis=0)).max() < 0.45 * np.abs(np.diff(motion.q, axis=0)).max()
    assert any("retimed" in note for note in slow.notes)
    assert retime(motion, 1.0) is motion


def test_a_fast_reach_is_retimed_until_the_joint_target_fits_the_limits(capture) -> None:  # noqa: ANN001
    card = load_card("lbr")
    plain = retarget(capture, card)
    slowed = retarget(capture, card, RetargetParams(retime=True))
    jam_speed = speed_ratios(plain.jam.q, card.model.velocity_limit, plain.fps).max()
    assert jam_speed > 1.0  # the capture asks more than the iiwa may
    assert slowed.retime_factor == pytest.approx(jam_speed / 0.9, rel=0.05)
    assert slowed.num_frames == int(np.ceil((plain.num_frames - 1) * slowed.retime_factor - 1e-9)) + 1
    assert slowed.metrics()["imk"]["retime_factor"] == slowed.retime_factor
    assert speed_ratios(slowed.jam.q, card.model.velocity_limit, slowed.fps).max() <= 1.0  # 0.9 asked
    # played slower, IMK no longer lags the joint target where the reach was too fast
    assert slowed.metrics()["imk"]["joint_error"] < plain.metrics()["imk"]["joint_error"]
    assert plain.retime_factor == 1.0


def test_retiming_options_are_checked() -> None:
    with pytest.raises(ParameterError, match="retime_speed_fraction"):
        RetargetParams(retime=True, retime_speed_fraction=0.0)
    with pytest.raises(ParameterError, match="max_retime_factor"):
        RetargetParams(max_retime_factor=0.5)
