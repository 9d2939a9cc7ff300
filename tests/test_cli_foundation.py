"""``xekbc robots`` and ``xekbc joint-matrix`` as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from lerobot_xekbc.resources import example_robot_data_dir

PAPER_K = {
    "nao": [[0, 1, 2], [1, 0, 2], [1, 0, 0]],
    "amir": [[2, 0, 1], [1, 0, 0], [1, 2, 0]],
    "mh5": [[0, 2, 1], [2, 1, 0], [2, 1, 0]],
    "lbr": [[0, 2, 1], [0, 2, 1], [0, 2, 1], [0, 0, 1]],
}


def xekbc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lerobot_xekbc.cli.main", *args], capture_output=True, text=True
    )


def test_robots_lists_the_cards() -> None:
    result = xekbc("robots", "--json")
    assert result.returncode == 0, result.stderr
    names = {row["name"]: row for row in json.loads(result.stdout)}
    assert set(PAPER_K) | {"human_5dof", "human_7dof"} <= set(names)
    assert names["lbr"]["dof"] == 7 and names["human_5dof"]["kind"] == "human"
    assert "nao" in xekbc("robots").stdout


@pytest.mark.parametrize("robot", sorted(PAPER_K))
def test_joint_matrix_json_for_each_card(robot: str) -> None:
    result = xekbc("joint-matrix", "--robot", robot, "--against", "human", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["K"] == PAPER_K[robot]
    assert len(report["joints"]) == sum(1 for row in PAPER_K[robot] for v in row if v)
    alignment = report["alignment"]
    assert alignment["against"] == "human_5dof"
    assert len(alignment["correspondence"]) == len(report["joints"])
    assert alignment["G_joint"] == max(c["G_joint"] for c in alignment["candidates"])


def test_joint_matrix_text_shows_K_and_the_alignment() -> None:
    result = xekbc("joint-matrix", "--robot", "lbr", "--against", "human")
    assert result.returncode == 0, result.stderr
    assert "[0 2 1]" in result.stdout and "[0 0 1]" in result.stdout
    assert "virtual fixed units" in result.stdout and "iiwa_joint_7" in result.stdout


def test_joint_matrix_of_an_arbitrary_urdf() -> None:
    panda = example_robot_data_dir() / "panda_description" / "urdf" / "panda.urdf"
    result = xekbc(
        "joint-matrix", "--urdf", str(panda), "--base", "panda_link0", "--tip", "panda_hand_tcp", "--json"
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert report["K"] == [[0, 2, 1], [0, 2, 1], [0, 2, 1], [0, 0, 1]]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--robot", "walle"), "unknown robot 'walle'; robot cards are:"),
        (("--urdf", "nowhere.urdf", "--base", "a", "--tip", "b"), "nowhere.urdf: URDF file not found"),
        (("--urdf", "x.urdf"), "--urdf needs --base LINK and --tip LINK"),
    ],
)
def test_bad_input_is_one_line_without_traceback(args: tuple[str, ...], message: str) -> None:
    result = xekbc("joint-matrix", *args)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr
