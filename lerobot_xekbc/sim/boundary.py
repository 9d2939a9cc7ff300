"""Where the simulator meets a dataset's units: the simulated arm's chain angles (rad) become the
observation a policy of the dataset reads, and its actions become joint targets (rad).

The conversion itself is ``DatasetUnits`` (``lerobot_xekbc.kinematics.lerobot_units``); this adds the
one thing the simulated chain lacks, the gripper motor of a LeRobot arm (the SO-101's ``gripper.pos``):
its joint is not in the chain, so it is not simulated, and it reads back the value it was last
commanded (clipped to its closed..open range), starting from the episode's first value, as the
dataset's own frames do (each frame's state is the previous frame's action).
"""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits


class UnitsBoundary:
    """Chain angles to dataset values and back for one rollout; ``units`` None: they are the same."""

    def __init__(self, units: DatasetUnits | None) -> None:
        self.units = None if units is None or units.radians else units
        self.gripper: float | None = None

    def reset(self, first_state: np.ndarray) -> None:
        """Start a rollout whose first ``observation.state`` (dataset units) is ``first_state``."""
        value = self.units.gripper_of(first_state) if self.units is not None else None
        self.gripper = None if value is None else float(value)

    def observe(self, q: np.ndarray) -> np.ndarray:
        """The dataset's ``observation.state`` of the simulated chain angles ``q`` (rad)."""
        q = np.asarray(q, float)
        return q.copy() if self.units is None else self.units.from_chain(q, self.gripper)

    def command(self, action: np.ndarray) -> np.ndarray:
        """The chain's joint target (rad) of an ``action`` in the dataset's units; a gripper value
        is held for the next observation."""
        action = np.asarray(action, float).reshape(-1)
        if self.units is None:
            return action
        if action.shape != (self.units.size,):
            raise ValueError(
                f"expected an action of {self.units.size} entries {list(self.units.names)} "
                f"({self.units.label}), got shape {action.shape}"
            )
        gripper = self.units.gripper_of(action)
        if gripper is not None:
            low, high = self.units.gripper_range()
            self.gripper = float(np.clip(gripper, low, high)) if np.isfinite(gripper) else self.gripper
        return self.units.to_chain(action)
