"""Jumps of a reconstructed end-effector path: single frames that move the end effector many times
further than the frames around them.

Where a demonstrated pose is out of a small arm's reach, the trajectory IMK can change from one way
of reaching towards it to another within a frame or two (the SO-101 on real-looking takes: 30 mm of
the end effector in one frame, 7 degrees of elbow flex, inside its URDF speed limits). The motion is
executable, but a policy learns such a jump poorly, and a larger IMK acceleration weight smooths it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

JUMP_RATIO = 10.0  # a frame's end-effector step over the median step around it
JUMP_MIN_M = 0.010  # and at least this long
WINDOW_S = 0.5  # the span of frames the median step is taken over
SLOWEST_M = 0.0005  # median steps below this count as this (a still arm's noise is no reference)


@dataclass(frozen=True)
class Jumps:
    """The frames whose end-effector step (from that frame to the next) is a jump, the longest such
    step (m) and its ratio to the median step around it."""

    frames: tuple[int, ...]
    longest_m: float
    ratio: float

    def __str__(self) -> str:
        shown = ", ".join(str(f) for f in self.frames[:6]) + (" ..." if len(self.frames) > 6 else "")
        return (
            f"the end effector jumps up to {1000 * self.longest_m:.0f} mm in one frame "
            f"({self.ratio:.0f}x its motion around there) at {len(self.frames)} frame(s): {shown}"
        )


def end_effector_jumps(positions: np.ndarray, fps: float) -> Jumps | None:
    """The jumps of an end-effector path ``positions`` (T, 3) in metres at ``fps``, or None."""
    path = np.asarray(positions, dtype=float)
    if len(path) < 3:
        return None
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    width = max(5, int(round(WINDOW_S * fps)) | 1)
    around = np.maximum(median_filter(steps, size=width, mode="nearest"), SLOWEST_M)
    ratios = steps / around
    jumps = np.flatnonzero((ratios > JUMP_RATIO) & (steps > JUMP_MIN_M))
    if not len(jumps):
        return None
    longest = int(jumps[np.argmax(steps[jumps])])
    return Jumps(tuple(int(f) for f in jumps), float(steps[longest]), float(ratios[longest]))
