"""``--robot.type=xekbc_sim``: one of our robot cards simulated in PyBullet as a LeRobot robot."""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from pathlib import Path

from lerobot.robots.config import RobotConfig

from lerobot_xekbc.errors import ParameterError
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M
from lerobot_xekbc.validation import AT_LEAST_0, AT_LEAST_1, POSITIVE, kind_of, number_problem


def _checked(value: object, field: str, problem: str | None) -> None:
    if problem is not None:
        raise ParameterError(f"--robot.{field}={value}: {problem}", field=field, reason=problem)


@RobotConfig.register_subclass("xekbc_sim")
@dataclass(kw_only=True)
class XekbcSimConfig(RobotConfig):
    """The simulated robot's settings.

    ``card`` is a bundled card's name or a card file; the robot reads and writes the motor values
    the card's ``[lerobot]`` table states (LeRobot's names and units), or the chain joints in rad
    for a card without one. Each ``send_action`` runs one control period, 1 / ``fps`` seconds, of
    ``substeps`` physics steps. ``max_relative_target`` caps each goal's distance from the present
    position (LeRobot units, one number or one per motor), as LeRobot's SO follower does. ``gui``
    opens PyBullet's viewer (it needs a display). ``log_path``, when set, receives a JSON log of
    every action requested, sent and reached, written when the robot disconnects.
    """

    card: str = "so101"
    fps: float = 30.0
    substeps: int = 8
    max_relative_target: float | dict[str, float] | None = None
    collision_guard: bool = True
    collision_margin: float = DEFAULT_MARGIN_M
    gui: bool = False
    log_path: Path | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.card, str) or not self.card.strip():
            _checked(self.card, "card", f"must name a robot card or a card file, not {kind_of(self.card)}")
        _checked(self.fps, "fps", number_problem(self.fps, POSITIVE))
        _checked(self.substeps, "substeps", number_problem(self.substeps, AT_LEAST_1, integer=True))
        self.fps = float(self.fps)
        _checked(self.collision_margin, "collision_margin", number_problem(self.collision_margin, AT_LEAST_0))
        self.collision_margin = float(self.collision_margin)
        cap = self.max_relative_target
        if isinstance(cap, dict):
            for motor, value in cap.items():
                _checked(value, f"max_relative_target.{motor}", number_problem(value, POSITIVE))
            self.max_relative_target = {str(m): float(v) for m, v in cap.items()}
        elif cap is not None:
            _checked(cap, "max_relative_target", number_problem(cap, POSITIVE))
            # LeRobot's ensure_safe_goal_position takes a float or a dict, not an int.
            self.max_relative_target = float(cap) if isinstance(cap, numbers.Real) else cap
        if self.log_path is not None:
            self.log_path = Path(self.log_path)
