"""Turn the command line's files, folders and globs into a list of demonstrations."""

from __future__ import annotations

import glob
from pathlib import Path

from lerobot_xekbc.errors import DemoFormatError

DEMO_SUFFIXES = (".trc", ".bvh", ".json")


def _is_openpose_folder(path: Path) -> bool:
    return path.is_dir() and any(path.glob("*_keypoints.json"))


def _demos_in_folder(folder: Path) -> list[Path]:
    if _is_openpose_folder(folder):
        return [folder]
    found = [
        p
        for p in sorted(folder.iterdir())
        if (p.is_file() and p.suffix.lower() in DEMO_SUFFIXES) or _is_openpose_folder(p)
    ]
    if not found:
        raise DemoFormatError(
            f"{folder}: no demonstration inside (OpenPose folders, .trc, .bvh or .json files)"
        )
    return found


def expand_inputs(inputs: list[str | Path]) -> list[Path]:
    """Demonstrations named by files, folders (an OpenPose folder, or a folder of demos) or globs,
    in order, each once."""
    demos: list[Path] = []
    for item in inputs:
        text = str(item)
        if any(ch in text for ch in "*?["):
            matches = [Path(m) for m in sorted(glob.glob(text, recursive=True))]
            if not matches:
                raise DemoFormatError(f"{text}: the pattern matches nothing")
            for match in matches:
                demos.extend(_demos_in_folder(match) if match.is_dir() else [match])
            continue
        path = Path(text)
        if not path.exists():
            raise DemoFormatError(f"{path}: no such file or folder")
        demos.extend(_demos_in_folder(path) if path.is_dir() else [path])
    unique: list[Path] = []
    for demo in demos:
        if demo.resolve() not in {d.resolve() for d in unique}:
            unique.append(demo)
    return unique
