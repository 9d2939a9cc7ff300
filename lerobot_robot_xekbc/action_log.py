"""What the simulated robot was asked, what it sent after the safety cap and the collision guard, and
where its joints ended."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot_xekbc.outputs import write_json


@dataclass
class ActionLog:
    """Every ``send_action`` of one connection, in LeRobot's names and units."""

    card: str
    names: list[str]
    units: str
    fps: float
    gripper_simulated: bool
    initial: dict[str, float] = field(default_factory=dict)
    steps: list[dict[str, dict[str, float]]] = field(default_factory=list)

    def add(self, requested: dict[str, float], sent: dict[str, float], reached: dict[str, float]) -> None:
        """One control period: the action as given, as sent (capped and guarded), and the state after it."""
        self.steps.append({"requested": requested, "sent": sent, "reached": reached})

    def write(self, path: Path) -> Path:
        """The log as JSON at ``path``, whole or not at all."""
        return write_json(
            path,
            {
                "card": self.card,
                "names": self.names,
                "units": self.units,
                "fps": self.fps,
                "gripper_simulated": self.gripper_simulated,
                "initial": self.initial,
                "steps": self.steps,
            },
        )
