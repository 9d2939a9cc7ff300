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
TIMESTAMP = "timestamp"  # every LeRobot frame's time since its episode's start (s)
ENVIRONMENT_STATE = "observation.environment_state"
# q_(t-1) beside q_t: the previous frame's state (the first frame's own), read by xekbc_ibc's
# pre-processor so that training needs no two-frame delta_timestamps window.
PREVIOUS_STATE = "observation.xekbc_previous_state"
EXTRA_PREFIX = "xekbc."
X_IMK = EXTRA_PREFIX + "x_imk"
EMBODIMENT = "observation.embodiment"  # a merged dataset's body of each frame (one-hot id, K, limits)
ROBOT_ID = EXTRA_PREFIX + "robot_id"  # a merged dataset's robot index of each frame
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
    def velocity_frames(self) -> int:
        """Frames k back that ``observation.xekbc_previous_state`` holds, q_(t-k) (meta/xekbc.json's
        ``velocity_frames``; 1, q_(t-1), for datasets built before it was stated)."""
        return int(self.provenance.get("velocity_frames") or 1)

    @property
    def column_frames(self) -> int | None:
        """The k of the ``observation.xekbc_previous_state`` column's q_(t-k), None without the column."""
        return self.velocity_frames if PREVIOUS_STATE in self.features else None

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

    @property
    def cross_embodiment(self) -> dict:
        """The merged dataset's layout and robots (``cross_embodiment`` of meta/xekbc.json), else {}."""
        return dict(self.provenance.get("cross_embodiment") or {})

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


# --------------------------------------------------------------------------- several robots
# meta/xekbc.json of a placed dataset (xekbc place-robot): the robot outside a policy's set it holds.
PLACED_KEY = "placed_robot"


@dataclass(frozen=True)
class MergedRobot:
    """One robot of a cross-embodiment dataset: its joints' entries of the shared vector."""

    name: str
    index: int  # its id (``xekbc.robot_id``, the one-hot position in ``observation.embodiment``)
    joint_names: tuple[str, ...]
    indices: tuple[int, ...]  # per joint, in chain order, its entry of observation.state / action
    mask: np.ndarray  # (size,) True where the robot has a joint
    episodes: tuple[int, ...]
    stats: dict  # its own state / action statistics (mean, std, min, max, ...), in its joints
    card: dict  # the robot card: name, title, URDF, chain links, source, and its [lerobot] table
    joint_limits: dict
    embodiment: np.ndarray  # (E,) its observation.embodiment: one-hot id, aligned K, lower, upper per entry

    def joints(self, shared: np.ndarray) -> np.ndarray:
        """The robot's own joint angles (..., dof) from shared vectors (..., size)."""
        return np.asarray(shared)[..., list(self.indices)]

    def shared(self, q: np.ndarray) -> np.ndarray:
        """Shared vectors (..., size) float32 of the robot's joint angles (..., dof) (:func:`shared_vector`)."""
        return shared_vector(q, self.indices, len(self.mask))


def shared_vector(q: np.ndarray, indices: tuple[int, ...], size: int) -> np.ndarray:
    """(..., size) float32: each joint angle of ``q`` (..., dof) at its entry, 0 where the robot has
    no joint; how a merged dataset writes a robot's state and action."""
    q = np.asarray(q)
    out = np.zeros((*q.shape[:-1], size), dtype=np.float32)
    out[..., list(indices)] = q
    return out


def embodiment_vector(
    index: int | None,
    robots: int,
    aligned_k: np.ndarray,
    indices: tuple[int, ...],
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """A robot's ``observation.embodiment``: its one-hot id among ``robots`` (all 0 for ``index``
    None, a robot outside the set), its aligned joint matrix flattened, then its lower and upper
    limits per entry of the shared vector (0 where it has no joint or the limit is unbounded)."""
    one_hot = np.zeros(robots, dtype=np.float32)
    if index is not None:
        one_hot[index] = 1.0
    aligned = np.asarray(aligned_k, dtype=np.float32).reshape(-1)
    size = len(aligned)
    bounds = [
        shared_vector(np.where(np.isfinite(v), v, 0.0), indices, size)
        for v in (np.asarray(lower, float), np.asarray(upper, float))
    ]
    return np.concatenate((one_hot, aligned, *bounds))


def embodiment_ids(embodiment_size: int, size: int) -> int:
    """How many robot ids open an ``observation.embodiment`` of ``embodiment_size`` entries over a
    shared vector of ``size`` (``embodiment_vector``: the one-hot, then K, lower, upper per entry)."""
    return embodiment_size - 3 * size


def merged_robots(info: DatasetInfo) -> dict[str, MergedRobot]:
    """Each robot of a cross-embodiment dataset (``xekbc build-dataset --merge``), by card name;
    a dataset of one robot is refused naming its ``meta/xekbc.json``."""
    merged = info.cross_embodiment
    where = info.root / PROVENANCE_FILE
    if not merged:
        raise DatasetError(f"{where}: not a cross-embodiment dataset (no 'cross_embodiment' entry)")
    size = int(info.features.get(STATE, {}).get("shape", (0,))[0])
    robots = {}
    for name, entry in (merged.get("robots") or {}).items():
        try:
            robot = MergedRobot(
                name=str(name),
                index=int(entry["index"]),
                joint_names=tuple(str(j) for j in entry["joint_names"]),
                indices=tuple(int(i) for i in entry["indices"]),
                mask=np.asarray(entry["mask"], dtype=bool),
                episodes=tuple(int(e) for e in entry["episodes"]),
                stats=dict(entry.get("stats") or {}),
                card=dict(entry.get("robot") or {}) | {"lerobot": entry.get("lerobot")},
                joint_limits=dict(entry.get("joint_limits") or {}),
                embodiment=embodiment_vector(
                    int(entry["index"]),
                    len(merged.get("robots") or {}),
                    np.asarray(entry["aligned_joint_matrix"]),
                    tuple(int(i) for i in entry["indices"]),
                    entry["joint_limits"]["lower"],
                    entry["joint_limits"]["upper"],
                ),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise DatasetError(f"{where}: robot '{name}' of cross_embodiment is incomplete ({err})") from None
        if len(robot.indices) != len(robot.joint_names) or any(not 0 <= i < size for i in robot.indices):
            raise DatasetError(
                f"{where}: robot '{name}': {len(robot.indices)} indices for {len(robot.joint_names)} joints "
                f"do not fit the {size} observation.state entries"
            )
        robots[robot.name] = robot
    return robots


def refuse_cross_embodiment(info: DatasetInfo, who: str) -> None:
    """Refuse, in one line naming the dataset, a cross-embodiment dataset to ``who``, which needs one
    robot's episodes in that robot's own joints."""
    merged = info.cross_embodiment
    if merged:
        names = ", ".join(merged.get("robots") or {})
        raise DatasetError(
            f"{info.root}: a cross-embodiment dataset ({names}); {who} needs one robot's own dataset "
            "(xekbc build-dataset without --merge)"
        )
