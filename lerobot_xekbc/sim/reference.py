"""An episode of an xekbc dataset as the reference a rollout is measured against.

The dataset's ``observation.state`` / ``action`` are in its own units (``DatasetUnits``: rad for URDF
angles, the SO-101's degrees and gripper for a dataset built for a card with a ``[lerobot]`` table);
the reference keeps them as they are and, converted once here, as chain angles (rad), which the
simulator, the metrics and the figures use.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_xekbc.datasets import ACTION, STATE, X_IMK, read_frames, read_info
from lerobot_xekbc.datasets.reader import refuse_cross_embodiment
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits
from lerobot_xekbc.policy.normalisation import units_of


@dataclass(frozen=True)
class Reference:
    """One episode: start state, the demonstrated targets and the IMK end-effector path.

    ``states`` / ``actions`` are chain angles (rad); ``units`` says what the dataset's own values are
    (None: the same angles) and ``dataset_states`` / ``dataset_actions`` hold them when they differ."""

    root: Path
    episode: int
    robot: str | None
    joint_names: tuple[str, ...]  # the chain joints
    fps: float
    task: str
    states: np.ndarray  # (T, dof) q_IMK(t), rad
    actions: np.ndarray  # (T, dof) q_IMK(t + 1), rad
    positions: np.ndarray | None  # (T, 3) x_IMK positions in the base frame, when the dataset has them
    units: DatasetUnits | None = None
    dataset_states: np.ndarray | None = None  # (T, entries) observation.state in the dataset's units
    dataset_actions: np.ndarray | None = None  # (T, entries) action in the dataset's units

    @property
    def steps(self) -> int:
        """Control steps of a rollout of this episode (its length)."""
        return len(self.actions)

    @property
    def q(self) -> np.ndarray:
        """Reference joint path over the T + 1 frames a rollout visits."""
        return np.concatenate((self.states, self.actions[-1:]), axis=0)

    @property
    def observed_states(self) -> np.ndarray:
        """(T, entries) ``observation.state`` as the dataset holds it."""
        return self.states if self.dataset_states is None else self.dataset_states

    @property
    def observed_actions(self) -> np.ndarray:
        """(T, entries) ``action`` as the dataset holds it (what a policy of the dataset outputs)."""
        return self.actions if self.dataset_actions is None else self.dataset_actions


def load_reference(root: str | Path, episode: int = 0) -> Reference:
    """Episode ``episode`` of the LeRobot dataset at ``root``, its values converted to chain angles."""
    info = read_info(root)
    info.require(STATE, ACTION)
    refuse_cross_embodiment(info, "a simulated rollout")
    units = units_of(info)
    keys = (STATE, ACTION) + ((X_IMK,) if X_IMK in info.features else ())
    frames = read_frames(info, keys, episodes=[episode])
    states, actions = frames[STATE].astype(float), frames[ACTION].astype(float)
    return Reference(
        root=info.root,
        episode=episode,
        robot=info.robot,
        joint_names=units.joint_names,
        fps=info.fps,
        task=info.tasks[0] if info.tasks else "",
        states=units.to_chain(states),
        actions=units.to_chain(actions),
        positions=frames[X_IMK][:, :3].astype(float) if X_IMK in frames else None,
        units=units,
        dataset_states=None if units.radians else states,
        dataset_actions=None if units.radians else actions,
    )
