"""An episode of an xekbc dataset as the reference a rollout is measured against."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_xekbc.datasets import ACTION, STATE, X_IMK, read_frames, read_info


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
    info = read_info(root)
    info.require(STATE, ACTION)
    keys = (STATE, ACTION) + ((X_IMK,) if X_IMK in info.features else ())
    frames = read_frames(info, keys, episodes=[episode])
    return Reference(
        root=info.root,
        episode=episode,
        robot=info.robot,
        joint_names=info.joint_names,
        fps=info.fps,
        task=info.tasks[0] if info.tasks else "",
        states=frames[STATE].astype(float),
        actions=frames[ACTION].astype(float),
        positions=frames[X_IMK][:, :3].astype(float) if X_IMK in frames else None,
    )
