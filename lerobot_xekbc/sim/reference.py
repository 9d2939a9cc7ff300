"""An episode of an xekbc dataset as the reference a rollout is measured against."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_builders.reading import STATE, dataset_identity, read_json
from lerobot_xekbc.errors import XekbcError

ENVIRONMENT_STATE = "observation.environment_state"
X_IMK = "xekbc.x_imk"


@dataclass(frozen=True)
class Reference:
    """One episode: start state, the demonstrated targets and the IMK end-effector path."""

    root: Path
    episode: int
    robot: str | None
    joint_names: tuple[str, ...]
    fps: float
    task: str
    states: np.ndarray  # (T, dof) observation.state = q_IMK(t)
    actions: np.ndarray  # (T, dof) action = q_IMK(t + 1)
    positions: np.ndarray | None  # (T, 3) x_IMK positions in the base frame, when the dataset has them

    @property
    def steps(self) -> int:
        """Control steps of a rollout of this episode (its length)."""
        return len(self.actions)

    @property
    def q(self) -> np.ndarray:
        """Reference joint path over the T + 1 frames a rollout visits."""
        return np.concatenate((self.states, self.actions[-1:]), axis=0)


def load_reference(root: str | Path, episode: int = 0) -> Reference:
    """Episode ``episode`` of the LeRobot dataset at ``root``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(root)
    robot, names = dataset_identity(root)
    info = read_json(root / "meta" / "info.json", "LeRobot dataset info")
    total = int(info.get("total_episodes", 0))
    if not 0 <= episode < total:
        raise XekbcError(f"{root}: episode {episode} does not exist (the dataset has {total} episodes)")
    dataset = LeRobotDataset(f"local/{root.name}", root=root, episodes=[episode])
    columns = dataset.hf_dataset.with_format("numpy")
    index = np.asarray(columns["episode_index"]).reshape(-1)
    keep = np.flatnonzero(index == episode)
    order = keep[np.argsort(np.asarray(columns["frame_index"]).reshape(-1)[keep])]

    def column(name: str) -> np.ndarray:
        return np.stack(columns[name])[order].astype(float).reshape(len(order), -1)

    if "action" not in info["features"]:
        raise XekbcError(f"{root / 'meta' / 'info.json'}: the dataset has no 'action' feature")
    positions = column(X_IMK)[:, :3] if X_IMK in info["features"] else None
    tasks = getattr(dataset.meta, "tasks", None)
    task = str(tasks.index[0]) if tasks is not None and len(tasks) else ""
    return Reference(
        root=root,
        episode=episode,
        robot=robot,
        joint_names=names,
        fps=float(info["fps"]),
        task=task,
        states=column(STATE),
        actions=column("action"),
        positions=positions,
    )
