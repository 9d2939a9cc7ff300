"""Simulation references built from a joint path, for tests that roll a controller out on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.sim.reference import Reference


def joint_path_reference(card: RobotCard, path: np.ndarray, fps: float = 30.0) -> Reference:
    """A radian episode of ``card``'s robot whose states are ``path`` (T + 1, dof) but its last row
    and whose actions are each next row."""
    return Reference(
        root=Path("."),
        episode=0,
        robot=card.name,
        joint_names=tuple(card.model.joint_names),
        fps=fps,
        task="",
        states=path[:-1],
        actions=path[1:],
        positions=None,
    )
