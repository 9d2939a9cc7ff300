"""A demonstration ready for retargeting: read, gaps filled, smoothed, arm angles fitted.

This is the demonstrator side of the pipeline (paper phases a-b) in one call; every later stage
starts from a :class:`Demonstration`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.kinematics.human_fit import HumanArmMotion, fit_human_arm
from lerobot_xekbc.skeleton import BODY25_NAMES, Body25Sequence, fill_gaps, load_demo, smooth, torso_frames

DEFAULT_MAX_GAP_FRAMES = 5
DEFAULT_SMOOTHING_HZ = 4.0


@dataclass(frozen=True)
class DemonstrationOptions:
    """How a demonstration file is read and prepared.

    ``reader_options`` go to the format's reader (units, up, fps, person, model, name_map, ...).
    ``smoothing_hz``: zero-phase Butterworth cut-off; None or 0 keeps the keypoints as read.
    ``dof``: 5 or 7 for the human arm model; None picks 7 when hand keypoints are present.
    """

    format: str | None = None
    reader_options: dict[str, Any] = field(default_factory=dict)
    max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES
    smoothing_hz: float | None = DEFAULT_SMOOTHING_HZ
    dof: int | None = 5


@dataclass(frozen=True)
class Demonstration:
    """The keypoints as read, as prepared, and the fitted human arm motion."""

    path: str
    raw: Body25Sequence
    sequence: Body25Sequence
    motion: HumanArmMotion
    options: DemonstrationOptions

    @property
    def notes(self) -> tuple[str, ...]:
        return self.sequence.source.notes + self.motion.notes


def prepare(
    raw: Body25Sequence, options: DemonstrationOptions = DemonstrationOptions(), path: str = ""
) -> Demonstration:
    """Fill gaps, smooth and fit the arm of an already-read sequence."""
    sequence = fill_gaps(raw, max_gap_frames=options.max_gap_frames)
    if options.smoothing_hz:
        sequence = smooth(sequence, cutoff_hz=options.smoothing_hz)
    motion = fit_human_arm(sequence, dof=options.dof)
    return Demonstration(
        path or (raw.source.files[0] if raw.source.files else ""), raw, sequence, motion, options
    )


def load_demonstration(
    path: str | Path, options: DemonstrationOptions = DemonstrationOptions()
) -> Demonstration:
    """Read a demonstration file or folder of any supported format and prepare it."""
    raw = load_demo(
        path, format=options.format, max_gap_frames=options.max_gap_frames, **options.reader_options
    )
    return prepare(raw, options, str(path))


def summarize(demo: Demonstration) -> dict[str, Any]:
    """The facts a user checks first, as JSON-ready values."""
    motion, raw = demo.motion, demo.raw
    missing = raw.missing_mask()
    flexion = np.degrees(motion.elbow_flexion)
    return {
        "path": demo.path,
        "format": raw.source.format,
        "frames": raw.num_frames,
        "fps": raw.fps,
        "duration_s": round(raw.num_frames / raw.fps, 6),
        "missing_keypoints": int(missing.sum()),
        "missing_by_keypoint": {BODY25_NAMES[k]: int(n) for k, n in enumerate(missing.sum(axis=0)) if n},
        "upper_arm_m": round(float(np.median(motion.upper_arm_lengths)), 6),
        "forearm_m": round(float(np.median(motion.forearm_lengths)), 6),
        "scale_constant_m": round(motion.scale_constant, 6),
        "elbow_flexion_deg": [round(float(flexion.min()), 3), round(float(flexion.max()), 3)],
        "dof": motion.spec.dof,
        "joint_names": list(motion.joint_names),
        "joint_range_deg": {
            name: [
                round(float(np.degrees(motion.q[:, j].min())), 3),
                round(float(np.degrees(motion.q[:, j].max())), 3),
            ]
            for j, name in enumerate(motion.joint_names)
        },
        "clamped_frames": int(motion.clamped_frames.sum()),
        "held_frames": int(motion.held_frames.sum()),
        "smoothing_hz": demo.options.smoothing_hz or None,
        "notes": list(demo.notes),
    }


def world_arm_points(demo: Demonstration) -> np.ndarray:
    """(T, 3, 3) shoulder, elbow and tip of the fitted arm model in the world frame."""
    from lerobot_xekbc.kinematics.human_arm import human_arm_model

    model = human_arm_model(demo.motion.spec)
    frames = torso_frames(demo.sequence)
    elbow_index = model.joint_names.index("elbow_roll")
    local = np.array([model.joint_origins(q)[[0, elbow_index, -1]] for q in demo.motion.q])
    return np.einsum("tij,tkj->tki", frames[:, :3, :3], local) + frames[:, None, :3, 3]
