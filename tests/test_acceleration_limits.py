"""Acceleration limits a card states: read by joint name, checked by the gate, met by retiming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_executable_retargeting import capture_like

from lerobot_xekbc.demonstration import DemonstrationOptions, prepare
from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.cards import read_card
from lerobot_xekbc.resources import robot_cards_dir
from lerobot_xekbc.retarget import RetargetParams, retarget
from lerobot_xekbc.retarget.executability import infeasibilities
from lerobot_xekbc.retarget.metrics import acceleration_ratios

JOINTS = [f"iiwa_joint_{k}" for k in range(1, 8)]


def iiwa_card(tmp_path: Path, table: str) -> Path:
    """The bundled iiwa card with an [acceleration_limits] table appended (URDF path made absolute)."""
    text = (robot_cards_dir() / "lbr.toml").read_text()
    urdf = load_card("lbr").urdf
    text = text.replace('urdf = "kuka_lbr_iiwa14_r820.urdf"', f'urdf = "{urdf}"')
    path = tmp_path / "lbr_accel.toml"
    path.write_text(text.replace('name = "lbr"', 'name = "lbr_accel"') + "\n" + table)
    return path


@pytest.fixture(scope="module")
def capture():  # noqa: ANN201
    return prepare(capture_like(seconds=4.0), DemonstrationOptions())


def test_stated_limits_are_read_in_chain_order(tmp_path: Path) -> None:
    card = read_card(iiwa_card(tmp_path, "[acceleration_limits]\niiwa_joint_2 = 3.0\niiwa_joint_1 = 4.0\n"))
    limit = card.acceleration_limit
    assert limit[0] == 4.0 and limit[1] == 3.0 and np.isinf(limit[2:]).all()
    assert load_card("lbr").acceleration_limit is None


@pytest.mark.parametrize(
    "table, message",
    [
        ("[acceleration_limits]\niiwa_joint_9 = 3.0\n", "iiwa_joint_9"),
        ("[acceleration_limits]\niiwa_joint_1 = -3.0\n", "iiwa_joint_1"),
        ("acceleration_limits = 3.0\n", "table of joint"),
    ],
)
def test_bad_limits_are_refused_by_name(tmp_path: Path, table: str, message: str) -> None:
    with pytest.raises(RobotModelError, match=message):
        load_card(iiwa_card(tmp_path, table))


def test_the_gate_refuses_a_motion_past_stated_limits_and_retiming_brings_the_target_inside(
    tmp_path: Path, capture
) -> None:  # noqa: ANN001
    limits = "\n".join(f"{name} = 8.0" for name in JOINTS)
    card = load_card(iiwa_card(tmp_path, "[acceleration_limits]\n" + limits + "\n"))
    result = retarget(capture, card)
    assert result.metrics()["jam"]["peak_acceleration_over_limit"] > 1.5
    problems = [p for p in infeasibilities(result, "jam") if p.check == "acceleration limit"]
    assert problems and "rad/s^2" in problems[0].detail and problems[0].detail.startswith("iiwa_joint_")
    slowed = retarget(capture, card, RetargetParams(retime=True))
    assert slowed.retime_factor > 1.0
    jam = acceleration_ratios(slowed.jam.q, card.acceleration_limit, slowed.fps).max()
    assert jam <= 1.0  # 0.9 asked, of the sampled target
    assert slowed.metrics()["jam"]["peak_acceleration_over_limit"] == jam
