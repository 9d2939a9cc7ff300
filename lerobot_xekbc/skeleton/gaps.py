"""Filling short gaps in the keypoints retargeting needs, and zero-phase low-pass smoothing.

scipy is imported inside the functions that need it: it takes most of a second to import, and
reading a demonstration should not pay for it.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, Body25Sequence, index

REQUIRED_KEYPOINTS: tuple[str, ...] = ("RShoulder", "RElbow", "RWrist", "LShoulder", "Neck", "MidHip")
"""Keypoints the right-arm retargeting and the torso frame need in every frame."""

FILLED_CONFIDENCE = 0.5
"""Confidence given to interpolated (or held) points, so they stay distinguishable from observed ones."""

FILL_METHODS: tuple[str, ...] = ("linear", "pchip")

FILTER_ORDER = 4
"""Order of the Butterworth low-pass design (run forward and backward)."""


def missing_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in a 1-D mask (stop exclusive)."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def _describe(start: int, stop: int, frames: int, count: bool = False) -> str:
    """'frames 10-17 (8 frames, at the start)'-style description of a run."""
    details = [f"{stop - start} frames"] if count else []
    details += ["at the start"] if start == 0 else ["at the end"] if stop == frames else []
    span = f"frame {start}" if stop - start == 1 else f"frames {start}-{stop - 1}"
    return span + (f" ({', '.join(details)})" if details else "")


def _source(seq: Body25Sequence) -> str:
    return ", ".join(seq.source.files) or seq.source.format


def fill_gaps(
    seq: Body25Sequence,
    max_gap_frames: int = 5,
    keypoints: Iterable[str | int] = REQUIRED_KEYPOINTS,
    method: str = "linear",
) -> Body25Sequence:
    """Interpolate runs of at most ``max_gap_frames`` missing frames in the given keypoints.

    Runs touching the start or end are filled by holding the nearest observed value. Longer runs, or
    a keypoint never observed, raise a DemoFormatError listing keypoints and frame ranges. Filled
    points get confidence :data:`FILLED_CONFIDENCE`; other keypoints are left as they are.
    """
    if method not in FILL_METHODS:
        raise DemoFormatError(
            f"unknown gap filling method {method!r}; expected one of {', '.join(FILL_METHODS)}"
        )
    if (
        isinstance(max_gap_frames, bool)
        or not isinstance(max_gap_frames, (int, np.integer))
        or max_gap_frames < 0
    ):
        raise DemoFormatError(f"max_gap_frames must be a non-negative integer, got {max_gap_frames!r}")
    targets = sorted({index(k) for k in keypoints})
    kp = np.array(seq.keypoints)
    frames = seq.num_frames
    too_long: list[str] = []
    filled: list[str] = []
    for k in targets:
        missing = kp[:, k, 3] <= 0
        runs = missing_runs(missing)
        if not runs:
            continue
        name = BODY25_NAMES[k]
        if missing.all():
            too_long.append(f"{name}: never observed ({frames} frames)")
            continue
        long_runs = [r for r in runs if r[1] - r[0] > max_gap_frames]
        if long_runs:
            too_long.append(
                f"{name}: " + ", ".join(_describe(a, b, frames, count=True) for a, b in long_runs)
            )
            continue
        observed = np.flatnonzero(~missing)
        gaps = np.flatnonzero(missing)
        if method == "linear" or len(observed) < 3:
            for axis in range(3):
                kp[gaps, k, axis] = np.interp(gaps, observed, kp[observed, k, axis])
        else:
            from scipy.interpolate import PchipInterpolator

            curve = PchipInterpolator(observed, kp[observed, k, :3], axis=0, extrapolate=False)
            inside = gaps[(gaps > observed[0]) & (gaps < observed[-1])]
            kp[inside, k, :3] = curve(inside)
            kp[gaps[gaps < observed[0]], k, :3] = kp[observed[0], k, :3]
            kp[gaps[gaps > observed[-1]], k, :3] = kp[observed[-1], k, :3]
        kp[gaps, k, 3] = FILLED_CONFIDENCE
        filled.append(f"{name} " + ", ".join(_describe(a, b, frames) for a, b in runs))
    if too_long:
        raise DemoFormatError(
            f"{_source(seq)}: gaps longer than {max_gap_frames} frames (max_gap_frames) in required keypoints: "
            + "; ".join(too_long)
        )
    if not filled:
        return seq
    note = (
        f"gaps of at most {max_gap_frames} frames filled by {method} interpolation (ends held, "
        f"confidence {FILLED_CONFIDENCE}): " + "; ".join(filled)
    )
    return seq.with_keypoints(kp, note=note)


def butterworth(cutoff_hz: float, fps: float, order: int = FILTER_ORDER) -> np.ndarray:
    """Second-order sections of the Butterworth low-pass at ``cutoff_hz`` for samples at ``fps``."""
    from scipy import signal

    return signal.butter(int(order), cutoff_hz, btype="low", fs=fps, output="sos")


def lowpass(points: np.ndarray, sos: np.ndarray) -> np.ndarray:
    """Zero-phase filter (T, K, 4) positions along time, run by run of observed frames per keypoint."""
    from scipy import signal

    out = points.copy()
    default_pad = 3 * (2 * len(sos) + 1)
    for k in range(points.shape[1]):
        for start, stop in missing_runs(points[:, k, 3] > 0):
            if stop - start >= 2:
                pad = min(default_pad, stop - start - 1)
                out[start:stop, k, :3] = signal.sosfiltfilt(
                    sos, points[start:stop, k, :3], axis=0, padlen=pad
                )
    return out


def smooth(
    seq: Body25Sequence, cutoff_hz: float | None = 6.0, order: int = FILTER_ORDER, reason: str | None = None
) -> Body25Sequence:
    """Zero-phase Butterworth low-pass of the positions (``order`` passed to the design, run forward
    and backward); each run of observed frames is filtered on its own. None or 0 disables it.
    ``reason`` (how the cut-off was chosen) joins the provenance note."""
    if not cutoff_hz:
        return seq
    nyquist = seq.fps / 2
    if not 0 < cutoff_hz < nyquist:
        raise DemoFormatError(
            f"smoothing cutoff {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz"
        )
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise DemoFormatError(f"smoothing order must be a positive integer, got {order!r}")
    sos = butterworth(cutoff_hz, seq.fps, order)
    hand = None if seq.hand_right is None else lowpass(seq.hand_right, sos)
    note = f"positions low-pass filtered: Butterworth order {order}, cutoff {cutoff_hz:g} Hz, zero-phase"
    note += f"; {reason}" if reason else ""
    return seq.with_keypoints(lowpass(seq.keypoints, sos), note=note, hand_right=hand)
