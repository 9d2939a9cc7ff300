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
from lerobot_xekbc.skeleton.gaps import REQUIRED_KEYPOINTS, lowpass, missing_runs

FILTER_ORDER = 4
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


def _sos(cutoff_hz: float, fps: float) -> np.ndarray:
    from scipy import signal

    return signal.butter(FILTER_ORDER, cutoff_hz, btype="low", fs=fps, output="sos")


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

    def residual(cutoff_hz: float) -> float:
        filtered = lowpass(points, _sos(cutoff_hz, seq.fps))
        return float(np.mean((filtered[..., :3] - points[..., :3])[observed] ** 2))

    noise_sos = _sos(NOISE_SHARE * nyquist, seq.fps)
    variance = residual(NOISE_SHARE * nyquist) / max(1.0 - _response_mean(noise_sos, seq.fps, lengths), 1e-6)
    grid = np.geomspace(MIN_CUTOFF_HZ, high, GRID_POINTS)
    risks = [
        residual(hz) - variance + 2.0 * variance * _response_mean(_sos(hz, seq.fps), seq.fps, lengths)
        for hz in grid
    ]
    hz = round(float(grid[int(np.argmin(risks))]), 2)
    noise = float(np.sqrt(variance))
    return CutoffChoice(
        hz,
        noise,
        sum(lengths),
        f"chosen from the keypoints (least estimated error to the motion; keypoint noise about "
        f"{1000 * noise:.1f} mm per coordinate)",
    )
