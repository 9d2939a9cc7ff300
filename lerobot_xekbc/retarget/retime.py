"""Retiming: slow a demonstration down so that its joint target fits a robot's speed limits.

A demonstrator can move faster than a robot may (a quick reach asks several times an industrial
arm's shoulder limit). By default the trajectory IMK follows within the limits and lags where it
must; retiming instead plays the whole episode slower, by one reported factor, so that the robot
can follow the joint target's speed everywhere.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from lerobot_xekbc.kinematics.human_fit import HumanArmMotion


def retime_factor(
    q_target: np.ndarray,
    mask: np.ndarray,
    fps: float,
    velocity_limit: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    fraction: float = 0.9,
    acceleration_limit: np.ndarray | None = None,
) -> float:
    """How many times slower the episode must play for its joint target (clipped into the
    position limits, copied joints only) to stay within ``fraction`` of every joint's speed
    limit and, when given, acceleration limit (accelerations fall with the factor squared):
    1.0 when it already does."""
    q = np.clip(np.asarray(q_target, float), lower, upper)
    copied = np.asarray(mask, bool)
    factor = 1.0
    if len(q) >= 2:
        speed = np.abs(np.diff(q, axis=0)).max(axis=0) * float(fps)
        factor = max(factor, _worst(speed, velocity_limit, copied, fraction))
    if acceleration_limit is not None and len(q) >= 3:
        acceleration = np.abs(np.diff(q, n=2, axis=0)).max(axis=0) * float(fps) ** 2
        factor = max(factor, float(np.sqrt(_worst(acceleration, acceleration_limit, copied, fraction))))
    return factor


def _worst(rate: np.ndarray, limit: np.ndarray, copied: np.ndarray, fraction: float) -> float:
    """The largest rate over its share of the limit, among copied joints with a finite limit."""
    limit = np.asarray(limit, float)
    checked = copied & np.isfinite(limit) & (limit > 0)
    return float((rate[checked] / (fraction * limit[checked])).max()) if checked.any() else 0.0


def retime(motion: HumanArmMotion, factor: float) -> HumanArmMotion:
    """The motion played ``factor`` times slower at the same frame rate: frames at k / fps of the
    slowed clock sample the original at k / (fps * factor), angles and points on a cubic spline,
    orientations by slerp, per-frame flags from the nearest original frame."""
    if not factor > 1.0:
        return motion
    frames = motion.num_frames
    source = np.arange(frames, dtype=float)
    count = int(np.ceil((frames - 1) * factor - 1e-9)) + 1  # the last frame ends the episode
    at = np.minimum(np.arange(count) / factor, frames - 1)

    def spline(values: np.ndarray) -> np.ndarray:
        # a cubic spline, so that accelerations fall with the factor squared (linear pieces would
        # keep a kink at every original frame)
        if frames < 4:
            flat = values.reshape(frames, -1)
            out = np.column_stack([np.interp(at, source, column) for column in flat.T])
            return out.reshape((count,) + values.shape[1:])
        return CubicSpline(source, values, axis=0)(at)

    nearest = np.rint(at).astype(int)
    rotations = Slerp(source, Rotation.from_matrix(motion.ee_rotation))(at).as_matrix()
    note = f"retimed {factor:.3g}x slower ({frames} -> {count} frames at {motion.fps:g} fps)"
    return dataclasses.replace(
        motion,
        q=spline(motion.q),
        ee_position=spline(motion.ee_position),
        ee_rotation=rotations,
        shoulder=spline(motion.shoulder),
        elbow=spline(motion.elbow),
        wrist=spline(motion.wrist),
        upper_arm_lengths=spline(motion.upper_arm_lengths),
        forearm_lengths=spline(motion.forearm_lengths),
        elbow_flexion=spline(motion.elbow_flexion),
        clamped_frames=motion.clamped_frames[nearest],
        held_frames=motion.held_frames[nearest],
        hand=None if motion.hand is None else spline(motion.hand),
        notes=(*motion.notes, note),
    )
