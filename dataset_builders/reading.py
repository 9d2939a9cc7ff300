"""Reading what a LeRobotDataset says about itself: its info, its robot, its state joint names."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_xekbc.errors import XekbcError

STATE = "observation.state"


def read_json(path: Path, what: str) -> dict:
    """A JSON object from ``path``, or an error naming the file."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise XekbcError(f"{path}: {what} not found") from None
    except json.JSONDecodeError as err:
        raise XekbcError(f"{path}: not valid JSON ({err})") from None


def dataset_identity(root: str | Path) -> tuple[str | None, tuple[str, ...]]:
    """The robot name (from meta/xekbc.json, when present) and state joint names of a dataset."""
    root = Path(root)
    info = read_json(root / "meta" / "info.json", "LeRobot dataset info")
    feature = info.get("features", {}).get(STATE)
    if feature is None:
        raise XekbcError(f"{root / 'meta' / 'info.json'}: the dataset has no '{STATE}' feature")
    names = feature.get("names") or []
    if isinstance(names, dict):
        names = next(iter(names.values()), [])
    robot = None
    if (root / "meta" / "xekbc.json").is_file():
        robot = read_json(root / "meta" / "xekbc.json", "xekbc metadata").get("robot", {}).get("name")
    return robot, tuple(str(n) for n in names)
