"""How the end-effector pose error is weighted, shared by the per-frame and trajectory IMK solvers."""

from __future__ import annotations

import math

import numpy as np


def rotation_weights(
    rotations: np.ndarray, tool_axis: np.ndarray, orientation_weight: float, roll_weight: float
) -> np.ndarray:
    """Per-frame weighting (T, 3, 3) of the rotation error: the roll about the tool axis keeps
    sqrt(roll_weight) of the orientation weight (a 5-DoF arm cannot match a full orientation)."""
    axes = rotations @ tool_axis
    outer = np.einsum("ti,tj->tij", axes, axes)
    return orientation_weight * (np.eye(3) - (1.0 - math.sqrt(roll_weight)) * outer)
