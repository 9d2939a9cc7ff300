"""Reading a LeRobot dataset the one way the package does: LeRobot's own metadata and dataset classes,
plus our provenance file ``meta/xekbc.json`` when the dataset was built by ``xekbc``.

Every stage that reads a dataset (the policy's statistics, the embodiment gap, the simulator's
reference, the benchmarks) goes through here, so a dataset is checked and described the same way
everywhere and a bad one is refused in one line naming its folder or file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.video_backend import video_backend

STATE = "observation.state"
ACTION = "action"
ENVIRONMENT_STATE = "observation.environment_state"
EXTRA_PREFIX = "xekbc."
X_IMK = EXTRA_PREFIX + "x_imk"
PROVENANCE_FILE = "meta/xekbc.json"
_INFO_FILE = "meta/info.json"
_ORDER = ("episode_index", "frame_index")


class DatasetError(XekbcError, ValueError):
    """A folder is not a readable LeRobot dataset, or lacks what a stage needs from it."""


@dataclass(frozen=True)
class DatasetInfo:
    """What a dataset says about itself: LeRobot's metadata and, for ours, the provenance file."""

    root: Path
    repo_id: str
    meta: Any  # lerobot.datasets.dataset_metadata.LeRobotDatasetMetadata
    provenance: dict  # the content of meta/xekbc.json; {} for a dataset built elsewhere

    @property
    def fps(self) -> float:
        """Frames per second."""
        return float(self.meta.fps)

    @property
    def episodes(self) -> int:
        """Number of episodes."""
        return int(self.meta.total_episodes)

    @property
    def features(self) -> dict[str, dict]:
        """LeRobot's feature specifications (dtype, shape, names) by key."""
        return dict(self.meta.features)

    @property
    def robot(self) -> str | None:
        """The robot card's name the dataset was built for (meta/xekbc.json), else None."""
        return (self.provenance.get("robot") or {}).get("name")

    @property
    def robot_type(self) -> str | None:
        """LeRobot's ``robot_type`` field of the dataset info."""
        return self.meta.robot_type

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names of the ``observation.state`` entries."""
        names = self.features.get(STATE, {}).get("names") or []
        if isinstance(names, dict):
            names = next(iter(names.values()), [])
        return tuple(str(n) for n in names)

    @property
    def tasks(self) -> tuple[str, ...]:
        """The task strings, in task-index order."""
        tasks = getattr(self.meta, "tasks", None)
        return tuple(str(t) for t in tasks.index) if tasks is not None else ()

    def joint_limits(self) -> tuple[list[float], list[float]] | None:
        """Lower and upper joint limits from meta/xekbc.json (unbounded joints as -inf / inf), or None
        when the dataset does not state them for every state entry."""
        limits = self.provenance.get("joint_limits") or {}
        lower, upper = limits.get("lower"), limits.get("upper")
        shape = self.features.get(STATE, {}).get("shape") or (0,)
        dof = int(shape[0])
        if lower is None or upper is None or len(lower) != dof or len(upper) != dof:
            return None
        return (
            [-np.inf if v is None else float(v) for v in lower],
            [np.inf if v is None else float(v) for v in upper],
        )

    def require(self, *keys: str) -> None:
        """Refuse a dataset without every feature in ``keys``, naming the first missing one."""
        for key in keys:
            if key not in self.features:
                raise DatasetError(f"{self.root / _INFO_FILE}: the dataset has no '{key}' feature")


def is_dataset(root: str | Path) -> bool:
    """Whether ``root`` looks like a LeRobot dataset folder (it holds the dataset info)."""
    return (Path(root) / _INFO_FILE).is_file()


def _repo_id(root: Path, repo_id: str | None) -> str:
    return repo_id or f"local/{root.name}"


def read_provenance(root: str | Path) -> dict:
    """The content of ``meta/xekbc.json``, or {} when the dataset has none."""
    path = Path(root) / PROVENANCE_FILE
    if not path.is_file():
        return {}
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DatasetError(f"{path}: not readable as JSON ({err})") from None
    if not isinstance(content, dict):
        raise DatasetError(f"{path}: expected a JSON object, found {type(content).__name__}")
    return content


def read_info(root: str | Path, repo_id: str | None = None) -> DatasetInfo:
    """LeRobot's metadata of the local dataset at ``root`` and our provenance, checked."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    root = Path(root)
    if not is_dataset(root):
        raise DatasetError(f"{root}: not a LeRobotDataset (no {_INFO_FILE})")
    try:
        meta = LeRobotDatasetMetadata(_repo_id(root, repo_id), root=root)
    except (OSError, ValueError, KeyError, TypeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DatasetError(f"{root}: LeRobot cannot read the dataset's metadata ({first})") from None
    return DatasetInfo(
        root=root, repo_id=_repo_id(root, repo_id), meta=meta, provenance=read_provenance(root)
    )


def open_dataset(info: DatasetInfo, episodes: list[int] | None = None) -> Any:
    """LeRobot's ``LeRobotDataset`` over ``episodes`` (all when None) of a dataset read by ``read_info``;
    a dataset without video names LeRobot's pyav decoder, so none is probed."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    for episode in episodes or ():
        if not 0 <= episode < info.episodes:
            raise DatasetError(
                f"{info.root}: episode {episode} does not exist (the dataset has {info.episodes} episodes)"
            )
    try:
        return LeRobotDataset(
            info.repo_id, root=info.root, episodes=episodes, video_backend=video_backend(info.features)
        )
    except (OSError, ValueError, KeyError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DatasetError(f"{info.root}: LeRobot cannot read the dataset's frames ({first})") from None


def read_frames(
    info: DatasetInfo, keys: tuple[str, ...] | list[str], episodes: list[int] | None = None
) -> dict[str, np.ndarray]:
    """The columns ``keys`` of every frame of ``episodes`` (all when None), through ``LeRobotDataset``,
    in episode then frame order: each an array with one row per frame, plus ``episode_index`` and
    ``frame_index``."""
    info.require(*keys)
    columns = open_dataset(info, episodes).hf_dataset.with_format("numpy")
    index = {name: np.asarray(columns[name]).reshape(-1) for name in _ORDER}
    keep = np.arange(len(index["episode_index"]))
    if episodes is not None:
        keep = np.flatnonzero(np.isin(index["episode_index"], episodes))
    order = keep[np.lexsort((index["frame_index"][keep], index["episode_index"][keep]))]
    frames = {name: np.stack(columns[name])[order].reshape(len(order), -1) for name in keys}
    return frames | {name: index[name][order] for name in _ORDER}
