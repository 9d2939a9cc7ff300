"""One entry point for every demonstration format: :func:`load_demo` picks the reader by path."""

from __future__ import annotations

import inspect
import json
from collections.abc import Callable
from pathlib import Path
from types import MappingProxyType
from typing import Any

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.azure_kinect import azure_kinect_from_dict, read_azure_kinect
from lerobot_xekbc.skeleton.body25 import Body25Sequence
from lerobot_xekbc.skeleton.bvh import read_bvh
from lerobot_xekbc.skeleton.openpose import keypoint_files, read_openpose_folder
from lerobot_xekbc.skeleton.trc import read_trc

SUPPORTED_FORMATS = MappingProxyType(
    {
        "openpose": "a folder of OpenPose *_keypoints.json files with 3D keypoints (--3d)",
        "trc": "a .trc marker file (OpenSim, Pose2Sim)",
        "bvh": "a .bvh motion capture file",
        "azure_kinect": "a .json Azure Kinect body tracking file (offline_processor output)",
    }
)
"""Format name -> what the path must be."""


_READERS: dict[str, Callable[..., Body25Sequence]] = {
    "openpose": read_openpose_folder,
    "trc": read_trc,
    "bvh": read_bvh,
    "azure_kinect": read_azure_kinect,
}


def _supported() -> str:
    return "; ".join(f"{name}: {what}" for name, what in SUPPORTED_FORMATS.items())


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (
        OSError,
        ValueError,
        RecursionError,
    ) as exc:  # ValueError: bad UTF-8, bad JSON, 4300+ digit integers
        raise DemoFormatError(f"{path}: not a readable JSON file ({exc})") from None


def _detect(path: Path) -> tuple[str, Any]:
    """Format name of ``path``, and the parsed document when detection had to read a JSON file."""
    if not path.exists():
        raise DemoFormatError(f"{path}: no such file or folder. Supported formats: {_supported()}")
    if path.is_dir():
        if keypoint_files(path):
            return "openpose", None
        content = sorted(p.name for p in path.iterdir())
        what = (
            "is empty" if not content else f"holds no *_keypoints.json files (e.g. {', '.join(content[:3])})"
        )
        raise DemoFormatError(f"{path}: the folder {what}. Supported formats: {_supported()}")
    suffix = path.suffix.lower()
    if suffix in (".trc", ".bvh"):
        return suffix[1:], None
    if suffix == ".json":
        doc = _load_json(path)
        if (
            isinstance(doc, dict)
            and isinstance(doc.get("frames"), list)
            and ("joint_names" in doc or "k4abt_sdk_version" in doc)
        ):
            return "azure_kinect", doc
        if isinstance(doc, dict) and "people" in doc:
            raise DemoFormatError(
                f"{path}: a single OpenPose frame file; pass the folder holding all *_keypoints.json frames ({path.parent})"
            )
        raise DemoFormatError(
            f"{path}: JSON that is neither Azure Kinect body tracking nor OpenPose. Supported formats: {_supported()}"
        )
    raise DemoFormatError(
        f"{path}: unsupported extension {path.suffix or '(none)'!r}. Supported formats: {_supported()}"
    )


def detect_format(path: str | Path) -> str:
    """The format name of ``path`` from its kind, extension and (for .json) content."""
    return _detect(Path(path))[0]


def load_demo(
    path: str | Path, format: str | None = None, *, max_gap_frames: int | None = None, **options: Any
) -> Body25Sequence:
    """Read any supported demonstration into a :class:`Body25Sequence`; options go to the reader.

    ``max_gap_frames`` (the gap-filling limit) goes to the readers that insert missing frames for
    absent frame numbers or timestamp gaps (OpenPose, Azure Kinect): longer gaps are refused before
    anything is allocated. The other readers have no such gaps and ignore it.
    """
    path = Path(path)
    doc = None
    if format is None:
        format, doc = _detect(path)
    elif format not in _READERS:
        raise DemoFormatError(f"unknown format {format!r}; supported formats: {_supported()}")
    elif not path.exists():
        raise DemoFormatError(f"{path}: no such file or folder. Supported formats: {_supported()}")
    reader = _READERS[format]
    accepted = [p.name for p in inspect.signature(reader).parameters.values() if p.kind is p.KEYWORD_ONLY]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise DemoFormatError(
            f"the {format} reader does not take option(s) {', '.join(unknown)}; it accepts {', '.join(accepted)}"
        )
    if max_gap_frames is not None and "max_gap_frames" in accepted:
        options["max_gap_frames"] = max_gap_frames
    if doc is not None:
        return azure_kinect_from_dict(doc, source=str(path), **options)
    return reader(path, **options)
