"""The package installs as LeRobot expects and finds its data folders from a wheel too."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_distribution_name_keeps_underscores_for_lerobot_discovery() -> None:
    names = {dist.metadata["Name"] for dist in importlib.metadata.distributions()}
    assert "lerobot_policy_xekbc" in names


def test_wheel_carries_robots_and_configs_and_resolves_them(tmp_path: Path) -> None:
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(REPO),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next(tmp_path.glob("lerobot_policy_xekbc-*.whl"))
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        archive.extractall(tmp_path / "site")
    assert "lerobot_xekbc/_data/robots/nao_v6_right_arm.urdf" in names
    assert "lerobot_xekbc/_data/configs/robots/lbr.toml" in names
    assert "lerobot_policy_xekbc/__init__.py" in names
    probe = (
        "from lerobot_xekbc.resources import robots_dir, robot_cards_dir; "
        "print(robots_dir()); print(robot_cards_dir())"
    )
    result = subprocess.run(
        [sys.executable, "-S", "-c", probe],
        env={"PYTHONPATH": str(tmp_path / "site")},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    robots, cards = (Path(line) for line in result.stdout.split())
    assert robots.is_relative_to(tmp_path / "site") and (robots / "amir740.urdf").is_file()
    assert (cards / "mh5.toml").is_file()
