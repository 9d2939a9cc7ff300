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
