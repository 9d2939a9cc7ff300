"""The low-pass cut-off a capture's own keypoints call for: the least estimated error to the motion.

Keypoints x = s + n, the motion s and white noise n of variance sigma² per coordinate, filtered by
the zero-phase Butterworth filter y = H x that :func:`~lerobot_xekbc.skeleton.gaps.smooth` applies,
have an expected squared error to the motion per sample of (Stein's unbiased risk estimate)

    R(f_c) = |y - x|² / N - sigma² + 2 sigma² tr(H) / N,

tr(H) / N being the mean of the filter's response |B(f)|² over the frequencies of the samples
(forward and backward: B twice). sigma² is read from what a filter at NOISE_SHARE of the Nyquist
frequency removes, where arm motion carries next to nothing: |y - x|² / N / (1 - tr(H) / N). The
cut-off is the one of least R on a grid between MIN_CUTOFF_HZ and MAX_CUTOFF_HZ: low for a noisy
capture of a slow motion, higher for a clean or a fast one.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.skeleton.body25 import Body25Sequence, index
from lerobot_xekbc.skeleton.gaps import REQUIRED_KEYPOINTS, butterworth, lowpass, missing_runs

MIN_CUTOFF_HZ = 0.5  # below it the filter takes the motion of a slow reach with the noise
MAX_CUTOFF_HZ = 6.0  # voluntary arm motion carries little above it (Pose2Sim's default cut-off)
NOISE_SHARE = 0.6  # of the Nyquist frequency: the filter whose residual measures the noise
GRID_POINTS = 40
MIN_FRAMES = 30  # observed frames per keypoint the estimate needs
FALLBACK_HZ = 4.0  # the cut-off where the capture is too short to estimate one


@dataclass(frozen=True)
class CutoffChoice:
    """A cut-off chosen from the keypoints, the noise it was weighed against, and why."""

    hz: float
    noise_m: float  # estimated keypoint noise, standard deviation per coordinate (NaN if not estimated)
    frames: int  # observed keypoint frames the estimate used
    note: str


def _response_mean(sos: np.ndarray, fps: float, lengths: list[int]) -> float:
    """tr(H) / N of the forward-backward filter over runs of these lengths (their DFT frequencies)."""
    from scipy import signal

    total = 0.0
    for n, count in Counter(lengths).items():
        freqs = np.abs(np.fft.fftfreq(n, 1.0 / fps))
        _, response = signal.sosfreqz(sos, worN=freqs, fs=fps)
        total += count * float(np.sum(np.abs(response) ** 2))
    return total / sum(lengths)


def choose_cutoff(seq: Body25Sequence, keypoints: Iterable[str] = REQUIRED_KEYPOINTS) -> CutoffChoice:
    """The cut-off (Hz) of least estimated error for ``keypoints`` (the ones the fit uses) of ``seq``."""
    columns = [index(name) for name in keypoints]
    points = seq.keypoints[:, columns]
    observed = np.zeros(points.shape[:2], dtype=bool)  # in a run the filter takes (2 frames or more)
    lengths = []
    for k in range(len(columns)):
        for start, stop in missing_runs(points[:, k, 3] > 0):
            if stop - start >= 2:
                observed[start:stop, k] = True
                lengths.append(stop - start)
    nyquist = seq.fps / 2.0
    high = min(MAX_CUTOFF_HZ, 0.8 * nyquist)
    if sum(lengths) < MIN_FRAMES * len(columns) or high <= MIN_CUTOFF_HZ:
        hz = min(FALLBACK_HZ, 0.8 * nyquist)
        return CutoffChoice(
            hz,
            float("nan"),
            sum(lengths),
            "too few observed frames to choose a cut-off from the data: the fixed one",
        )

    def removed_and_kept(cutoff_hz: float) -> tuple[float, float]:
        """|y - x|² / N of the filter at ``cutoff_hz``, and its tr(H) / N."""
        sos = butterworth(cutoff_hz, seq.fps)
        filtered = lowpass(points, sos)
        removed = float(np.mean((filtered[..., :3] - points[..., :3])[observed] ** 2))
        return removed, _response_mean(sos, seq.fps, lengths)

    removed, kept = removed_and_kept(NOISE_SHARE * nyquist)
    variance = removed / max(1.0 - kept, 1e-6)
    grid = np.geomspace(MIN_CUTOFF_HZ, high, GRID_POINTS)
    risks = [removed - variance + 2.0 * variance * kept for removed, kept in map(removed_and_kept, grid)]
    hz = round(float(grid[int(np.argmin(risks))]), 2)
    noise = float(np.sqrt(variance))
    return CutoffChoice(
        hz,
        noise,
        sum(lengths),
        f"chosen from the keypoints (least estimated error to the motion; keypoint noise about "
        f"{1000 * noise:.1f} mm per coordinate)",
    )
