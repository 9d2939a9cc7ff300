"""The simulated robot's own error: an action or a log it cannot take, named by key or path."""

from __future__ import annotations

from lerobot_xekbc.errors import XekbcError


class SimRobotError(XekbcError, ValueError):
    """An action names a motor the card does not have, holds a value that is not a finite number,
    or the simulator cannot open its viewer."""
