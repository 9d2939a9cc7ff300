"""Retiming: slow a demonstration down so that its joint target fits a robot's speed limits.

A demonstrator can move faster than a robot may (a quick reach asks several times an industrial
arm's shoulder limit). By default the trajectory IMK follows within the limits and lags where it
must; retiming instead plays the whole episode slower, by one reported factor, so that the robot
can follow the joint target's speed everywhere.
"""

from __future__ import annotations

import dataclasses

import numpy as np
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
) -> float:
    """How many times slower the episode must play for its joint target (clipped into the
    position limits, copied joints only) to stay within ``fraction`` of every joint's speed
    limit: 1.0 when it already does."""
    q = np.clip(np.asarray(q_target, float), lower, upper)
    if len(q) < 2:
        return 1.0
    speed = np.abs(np.diff(q, axis=0)).max(axis=0) * float(fps)
    copied = np.asarray(mask, bool) & np.isfinite(velocity_limit) & (velocity_limit > 0)
    if not copied.any():
        return 1.0
    return max(1.0, float((speed[copied] / (fraction * velocity_limit[copied])).max()))


def retime(motion: HumanArmMotion, factor: float) -> HumanArmMotion:
    """The motion played ``factor`` times slower at the same frame rate: frames at k / fps of the
    slowed clock sample the original at k / (fps * factor), angles and points linearly,
    orientations by slerp, per-frame flags from the nearest original frame."""
    if not factor > 1.0:
        return motion
    frames = motion.num_frames
    source = np.arange(frames, dtype=float)
    count = int(np.ceil((frames - 1) * factor - 1e-9)) + 1  # the last frame ends the episode
    at = np.minimum(np.arange(count) / factor, frames - 1)

    def linear(values: np.ndarray) -> np.ndarray:
        flat = values.reshape(frames, -1)
        out = np.column_stack([np.interp(at, source, column) for column in flat.T])
        return out.reshape((count,) + values.shape[1:])

    nearest = np.rint(at).astype(int)
    rotations = Slerp(source, Rotation.from_matrix(motion.ee_rotation))(at).as_matrix()
    note = f"retimed {factor:.3g}x slower ({frames} -> {count} frames at {motion.fps:g} fps)"
    return dataclasses.replace(
        motion,
        q=linear(motion.q),
        ee_position=linear(motion.ee_position),
        ee_rotation=rotations,
        shoulder=linear(motion.shoulder),
        elbow=linear(motion.elbow),
        wrist=linear(motion.wrist),
        upper_arm_lengths=linear(motion.upper_arm_lengths),
        forearm_lengths=linear(motion.forearm_lengths),
        elbow_flexion=linear(motion.elbow_flexion),
        clamped_frames=motion.clamped_frames[nearest],
        held_frames=motion.held_frames[nearest],
        hand=None if motion.hand is None else linear(motion.hand),
        notes=(*motion.notes, note),
    )
