"""Calibrated human-likeness: where a motion's energies fall among held-out human frames.

The embodiment model's energy has no absolute scale (InfoNCE leaves its offset free), so a raw
energy says little on its own. The demonstrator's frames are split in time into blocks the model
trains on and blocks it never sees; a motion's **human percentile** is the median, over its
frames, of the percentile rank of each frame's energy among the held-out human frames' energies.
A held-out human frame scores about 50 by construction; a motion is called human-like when its
score is at most :data:`HUMAN_LIKE_PERCENTILE`. A percentile needs no model of the energy's
distribution (a likelihood ratio would need the normaliser InfoNCE does not learn) and is the
same for any monotone change of the energy's scale.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.embodiment.features import EmbodimentMotion

HUMAN_LIKE_PERCENTILE = 90.0
"""Highest human percentile still called human-like (held-out human motion scores about 50)."""


@dataclass(frozen=True)
class HumanSplit:
    """Which frames of a demonstration the model trains on and which it holds out: blocks of
    ``block_seconds``, every ``every``-th block held out (the last block of a demonstration shorter
    than ``every`` blocks; the first block always trains)."""

    block_seconds: float = 1.0
    every: int = 5

    def held_out(self, frames: int, fps: float) -> np.ndarray:
        """(T,) True on held-out frames."""
        block = max(3, round(self.block_seconds * fps))
        index = np.arange(frames) // block
        held = (index % self.every) == self.every - 1
        if not held.any() and index[-1] >= 1:  # shorter than ``every`` blocks: hold out the last one
            held = index == index[-1]
        return held

    def parts(self, motion: EmbodimentMotion) -> tuple[list[EmbodimentMotion], list[EmbodimentMotion]]:
        """The motion cut into its training runs and its held-out blocks (each a motion of its own,
        so no state or action straddles the two)."""
        held = self.held_out(motion.num_frames, motion.fps)
        train, test = [], []
        edges = np.flatnonzero(np.diff(held.astype(int))) + 1
        for start, stop in zip(np.r_[0, edges], np.r_[edges, motion.num_frames], strict=True):
            if stop - start >= 3:
                (test if held[start] else train).append(_slice(motion, start, stop))
        return train, test

    def scored(self, frames: int, fps: float) -> np.ndarray:
        """(T,) True on frames whose (s_t, a_t) lies wholly inside a held-out block: the frames a
        human score may use."""
        held = self.held_out(frames, fps)
        inside = held.copy()
        inside[1:] &= held[:-1]
        inside[:-1] &= held[1:]
        inside[[0, -1]] = False
        return inside


def _slice(motion: EmbodimentMotion, start: int, stop: int) -> EmbodimentMotion:
    return dataclasses.replace(
        motion,
        Q=motion.Q[start:stop],
        positions=motion.positions[start:stop],
        rotations=motion.rotations[start:stop],
    )


@dataclass(frozen=True)
class HumanCalibration:
    """The held-out human frames' energies, sorted, and the scores measured against them."""

    energies: np.ndarray

    @classmethod
    def from_energies(cls, energies: np.ndarray) -> HumanCalibration:
        values = np.asarray(energies, float)
        values = np.sort(values[np.isfinite(values)])
        if values.size == 0:
            raise ValueError("no held-out human frames to calibrate against")
        return cls(values)

    def frame_percentiles(self, energies: np.ndarray) -> np.ndarray:
        """Percentile rank (0-100) of each finite energy among the held-out human energies (ties
        counted half)."""
        values = np.asarray(energies, float)
        values = values[np.isfinite(values)]
        below = np.searchsorted(self.energies, values, side="left")
        at_or_below = np.searchsorted(self.energies, values, side="right")
        return 100.0 * (below + at_or_below) / (2.0 * self.energies.size)

    def percentile(self, energies: np.ndarray) -> float:
        """The motion's human percentile: the median of its frames' percentile ranks."""
        ranks = self.frame_percentiles(energies)
        return float(np.median(ranks)) if ranks.size else float("nan")

    def human_like(self, energies: np.ndarray) -> bool:
        return self.percentile(energies) <= HUMAN_LIKE_PERCENTILE
