"""PyBullet's viewer window on a simulated arm: a second client whose joints copy the simulation's."""

from __future__ import annotations

import os
import sys

from lerobot_robot_xekbc.errors import SimRobotError
from lerobot_xekbc.sim.simulation import ArmSimulation, native_output_silenced

with native_output_silenced():
    import pybullet as p


def check_display() -> None:
    """Refuse the viewer, before any work, on a Linux machine without a display."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise SimRobotError(
            "--robot.gui=true: PyBullet's viewer needs a display and DISPLAY is not set; "
            "run with --robot.gui=false (the default) on a machine without one"
        )


class Viewer:
    """The arm of ``sim`` drawn in its own client (``p.GUI`` by default); ``show`` copies the joints."""

    def __init__(self, sim: ArmSimulation, mode: int | None = None) -> None:
        mode = p.GUI if mode is None else mode
        if mode == p.GUI:
            check_display()
        self.sim = sim
        self.client = p.connect(mode)
        if self.client < 0:
            raise SimRobotError("--robot.gui=true: PyBullet could not open its viewer window")
        self.body = p.loadURDF(str(sim.card.urdf), useFixedBase=True, physicsClientId=self.client)
        self.indices = list(sim.joint_indices) + list(sim.locked_indices)
        self.show()

    def show(self) -> None:
        """Put the viewer's joints where the simulation's are."""
        states = p.getJointStates(self.sim.body, self.indices, physicsClientId=self.sim.client)
        for index, state in zip(self.indices, states, strict=True):
            p.resetJointState(self.body, index, state[0], 0.0, physicsClientId=self.client)

    def joint_positions(self) -> list[float]:
        """The viewer's joint positions (rad), in the order of ``indices``."""
        return [s[0] for s in p.getJointStates(self.body, self.indices, physicsClientId=self.client)]

    def close(self) -> None:
        """Close the viewer's client (idempotent)."""
        if self.client is not None and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = None  # type: ignore[assignment]
