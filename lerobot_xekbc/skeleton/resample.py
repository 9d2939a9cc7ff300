"""Resample a sequence to another frame rate (linear interpolation of positions)."""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import Body25Sequence


def _interpolate(points: np.ndarray, source_t: np.ndarray, target_t: np.ndarray) -> np.ndarray:
    index = np.clip(np.searchsorted(source_t, target_t, side="right") - 1, 0, len(source_t) - 2)
    weight = ((target_t - source_t[index]) / (source_t[index + 1] - source_t[index]))[:, None, None]
    before, after = points[index], points[index + 1]
    out = np.empty((len(target_t),) + points.shape[1:])
    out[..., :3] = (1 - weight) * before[..., :3] + weight * after[..., :3]
    out[..., 3] = np.minimum(before[..., 3], after[..., 3])  # missing if either neighbour is
    out[out[..., 3] <= 0] = [np.nan, np.nan, np.nan, 0.0]
    return out


MAX_RESAMPLED_FRAMES = 1_000_000
"""Most frames a resampled sequence may have (about 9 hours at 30 fps, 200 MB of keypoints)."""


def resample(seq: Body25Sequence, fps: float) -> Body25Sequence:
    """The sequence at ``fps`` over the same duration (frames at k / fps, k = 0, 1, ...)."""
    try:
        fps = float(fps)
    except (TypeError, ValueError):
        raise DemoFormatError(f"target fps must be a number, got {fps!r}") from None
    if not np.isfinite(fps) or fps <= 0:
        raise DemoFormatError(f"target fps must be positive, got {fps}")
    if abs(fps - seq.fps) < 1e-9:
        return seq
    if seq.num_frames < 2:
        raise DemoFormatError("a single-frame sequence cannot be resampled")
    source_t = seq.times
    frames = source_t[-1] * fps + 1
    if not frames <= MAX_RESAMPLED_FRAMES:
        raise DemoFormatError(
            f"resampling {seq.num_frames} frames at {seq.fps:g} fps ({source_t[-1]:g} s) to {fps:g} fps would make "
            f"{frames:.3g} frames (at most {MAX_RESAMPLED_FRAMES})"
        )
    target_t = np.arange(0.0, source_t[-1] + 1e-9, 1.0 / fps)
    keypoints = _interpolate(seq.keypoints, source_t, target_t)
    hand = None if seq.hand_right is None else _interpolate(seq.hand_right, source_t, target_t)
    note = f"resampled from {seq.fps:g} to {fps:g} fps ({seq.num_frames} -> {len(target_t)} frames, linear)"
    return Body25Sequence(keypoints, fps, hand, seq.source.with_notes(note))
