"""Exceptions with messages that name the file, frame, joint or field at fault.

The command line prints these as one-line errors (no traceback); anything else is a bug.
"""

from __future__ import annotations


class XekbcError(Exception):
    """Base class of every error this package raises on bad input."""


class DemoFormatError(XekbcError, ValueError):
    """A demonstration file cannot be read as a human skeleton sequence."""


class RobotModelError(XekbcError, ValueError):
    """A robot description (URDF, links, joints, card) cannot be used."""


class JointMatrixError(XekbcError, ValueError):
    """A kinematic chain cannot be written as a joint matrix, or two matrices do not align."""


class ParameterError(XekbcError, ValueError):
    """A parameter or option value has the wrong type or lies outside its range.

    ``field`` names the parameter and ``reason`` says what it must be, so a command line can
    restate the error in terms of its own option names.
    """

    def __init__(self, message: str, field: str = "", reason: str = "") -> None:
        super().__init__(message)
        self.field = field
        self.reason = reason
