"""Open a Rerun recording that is saved to a file, with the project's timelines.

Every recording has two timelines: ``frame`` (sequence) and ``time`` (seconds), and the world
entity is right-handed Z-up (metres).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

APP_ID = "lerobot_xekbc"


def open_recording(path: str | Path, recording_name: str | None = None) -> rr.RecordingStream:
    """A recording stream writing to ``path`` (folders created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APP_ID, recording_id=recording_name)
    rec.save(str(path))
    if recording_name:
        rec.send_recording_name(recording_name)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return rec


def set_frame(rec: rr.RecordingStream, frame: int, fps: float) -> None:
    """Move both timelines to ``frame``."""
    rec.set_time("frame", sequence=int(frame))
    rec.set_time("time", duration=float(frame) / float(fps))


def time_columns(frames: int, fps: float) -> list[rr.TimeColumn]:
    """Index columns for ``send_columns`` over frames 0..frames-1."""
    index = np.arange(frames)
    return [rr.TimeColumn("frame", sequence=index), rr.TimeColumn("time", duration=index / float(fps))]


def send_series(
    rec: rr.RecordingStream,
    entity: str,
    values: np.ndarray,
    fps: float,
    color: tuple[int, int, int] | None = None,
    name: str | None = None,
) -> None:
    """A scalar time series (NaN entries are skipped) under ``entity``, drawn in ``color`` and named
    ``name`` in the legend when given (otherwise Rerun picks them)."""
    if color is not None or name is not None:
        rec.log(
            entity,
            rr.SeriesLines(colors=None if color is None else [color], names=None if name is None else [name]),
            static=True,
        )
    values = np.asarray(values, dtype=float)
    keep = np.isfinite(values)
    index = np.flatnonzero(keep)
    rec.send_columns(
        entity,
        indexes=[rr.TimeColumn("frame", sequence=index), rr.TimeColumn("time", duration=index / float(fps))],
        columns=rr.Scalars.columns(scalars=values[keep]),
    )
