"""LeRobot's video decoder for a dataset, chosen so that a dataset without video probes none.

Left to itself, ``LeRobotDataset`` picks its decoder by importing torchcodec, and where torchcodec
cannot load (no FFmpeg shared libraries) it logs a 100-line warning, even for a dataset that holds
no video. Our datasets hold none; for them the decoder is named (``pyav``, never used), and for a
dataset with video LeRobot chooses as it always does, its warning included.
"""

from __future__ import annotations

from collections.abc import Mapping

NO_VIDEO_BACKEND = "pyav"


def has_video(features: Mapping[str, Mapping[str, object]]) -> bool:
    """Whether any LeRobot feature (``{key: {"dtype": ...}}``) is stored as video."""
    return any(spec.get("dtype") == "video" for spec in features.values())


def video_backend(features: Mapping[str, Mapping[str, object]]) -> str | None:
    """The ``video_backend`` to give ``LeRobotDataset``: ``pyav`` when no feature is a video (nothing
    is decoded, nothing is probed), None for a dataset with video (LeRobot's own choice and warnings)."""
    return None if has_video(features) else NO_VIDEO_BACKEND
