"""A demonstration ready for retargeting: read, gaps filled, smoothed, arm angles fitted.

This is the demonstrator side of the pipeline (paper phases a-b) in one call; every later stage
starts from a :class:`Demonstration`. A demonstration is of one arm, the right by default; the left
arm's is the right arm of the body mirrored across its sagittal plane
(``kinematics.human_fit.mirror_body``), so every later stage treats it as a right arm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.human_fit import (
    ARMS,
    HumanArmMotion,
    check_arm_present,
    fit_human_arm,
    fit_keypoints,
    mirror_body,
)
from lerobot_xekbc.skeleton import BODY25_NAMES, Body25Sequence, fill_gaps, load_demo, smooth, torso_frames
from lerobot_xekbc.skeleton.cutoff import choose_cutoff

DEFAULT_MAX_GAP_FRAMES = 5
AUTO_SMOOTHING = "auto"
DEFAULT_SMOOTHING: float | str = 4.0


@dataclass(frozen=True)
class DemonstrationOptions:
    """How a demonstration file is read and prepared.

    ``reader_options`` go to the format's reader (units, up, fps, person, model, name_map, ...).
    ``smoothing_hz``: zero-phase Butterworth cut-off in Hz (default 4), or ``"auto"`` to choose it
    from the keypoints (``skeleton.cutoff``: the least estimated error to the motion, between 0.5
    and 6 Hz); None or 0 keeps the keypoints as read.
    ``dof``: 5 or 7 for the human arm model; None picks 7 when hand keypoints are present.
    ``arm``: the demonstrator's arm, ``right`` or ``left`` (fitted on the mirrored body).
    """

    format: str | None = None
    reader_options: dict[str, Any] = field(default_factory=dict)
    max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES
    smoothing_hz: float | str | None = DEFAULT_SMOOTHING
    dof: int | None = 5
    arm: str = "right"

    def __post_init__(self) -> None:
        if self.arm not in ARMS:
            raise XekbcError(f"arm must be one of {', '.join(ARMS)}, not {self.arm!r}")
        if isinstance(self.smoothing_hz, str) and self.smoothing_hz != AUTO_SMOOTHING:
            raise XekbcError(
                f"smoothing_hz must be a number of Hz or '{AUTO_SMOOTHING}', not {self.smoothing_hz!r}"
            )


@dataclass(frozen=True)
class Demonstration:
    """The keypoints as read, as prepared, and the fitted human arm motion.

    For the left arm ``sequence`` is the prepared body mirrored across its sagittal plane: the body
    whose right arm was fitted, so its hand, skeleton and arm points go with ``motion``.
    """

    path: str
    raw: Body25Sequence
    sequence: Body25Sequence
    motion: HumanArmMotion
    options: DemonstrationOptions
    # The cut-off (Hz) the keypoints were filtered at (with "auto", the one chosen); None if unfiltered.
    smoothing_hz: float | None = None

    @property
    def notes(self) -> tuple[str, ...]:
        return self.sequence.source.notes + self.motion.notes

    @property
    def arm(self) -> str:
        """The demonstrator's arm this demonstration is of (``right`` or ``left``)."""
        return self.options.arm


def _where(raw: Body25Sequence, path: str) -> str:
    return path or (raw.source.files[0] if raw.source.files else raw.source.format)


def prepare(
    raw: Body25Sequence, options: DemonstrationOptions = DemonstrationOptions(), path: str = ""
) -> Demonstration:
    """Fill gaps, smooth and fit the arm (``options.arm``) of an already-read sequence."""
    return prepare_arms(raw, options, (options.arm,), path)[options.arm]


def prepare_arms(
    raw: Body25Sequence,
    options: DemonstrationOptions = DemonstrationOptions(),
    arms: Sequence[str] = ARMS,
    path: str = "",
) -> dict[str, Demonstration]:
    """One demonstration per arm of an already-read sequence, gaps filled and smoothed once.

    Every arm is checked to be in the capture before any work: an arm whose shoulder, elbow or
    wrist is in no frame is refused, naming the arm and the file."""
    for arm in arms:
        if arm not in ARMS:
            raise XekbcError(f"arm must be one of {', '.join(ARMS)}, not {arm!r}")
        check_arm_present(raw, arm, _where(raw, path))
    needed = list(dict.fromkeys(name for arm in arms for name in fit_keypoints(arm)))
    sequence = fill_gaps(raw, max_gap_frames=options.max_gap_frames, keypoints=needed)
    cutoff_hz = options.smoothing_hz or None
    if cutoff_hz == AUTO_SMOOTHING:
        choice = choose_cutoff(sequence, needed)
        cutoff_hz = choice.hz
        sequence = smooth(sequence, cutoff_hz=cutoff_hz, reason=choice.note)
    elif cutoff_hz:
        sequence = smooth(sequence, cutoff_hz=cutoff_hz)
    demos = {}
    for arm in arms:
        body = mirror_body(sequence) if arm == "left" else sequence  # the body whose right arm is fitted
        motion = fit_human_arm(sequence, dof=options.dof, arm=arm)
        demos[arm] = Demonstration(
            path or (raw.source.files[0] if raw.source.files else ""),
            raw,
            body,
            motion,
            replace(options, arm=arm),
            cutoff_hz,
        )
    return demos


def arm_demonstrations(demo: Demonstration, arms: Sequence[str]) -> dict[str, Demonstration]:
    """``demo`` and the demonstrations of the other ``arms`` from the same capture, read once."""
    missing = [arm for arm in arms if arm != demo.arm]
    others = prepare_arms(demo.raw, demo.options, missing, demo.path) if missing else {}
    return {arm: demo if arm == demo.arm else others[arm] for arm in arms}


def load_demonstration(
    path: str | Path, options: DemonstrationOptions = DemonstrationOptions()
) -> Demonstration:
    """Read a demonstration file or folder of any supported format and prepare it."""
    return prepare(_read(path, options), options, str(path))


def load_arms(
    path: str | Path, options: DemonstrationOptions = DemonstrationOptions(), arms: Sequence[str] = ARMS
) -> dict[str, Demonstration]:
    """Read a demonstration once and prepare one demonstration per arm (:func:`prepare_arms`)."""
    return prepare_arms(_read(path, options), options, arms, str(path))


def _read(path: str | Path, options: DemonstrationOptions) -> Body25Sequence:
    return load_demo(
        path, format=options.format, max_gap_frames=options.max_gap_frames, **options.reader_options
    )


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
        "smoothing_hz": demo.smoothing_hz,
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
