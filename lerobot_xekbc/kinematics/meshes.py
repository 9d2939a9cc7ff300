"""Where a URDF's mesh files are: ``package://``, ``file://`` and relative names resolved on disk."""

from __future__ import annotations

from pathlib import Path

from lerobot_xekbc.kinematics.collision import mesh_folders


def resolve_mesh(filename: str, urdf: str | Path) -> Path | None:
    """The file a ``<mesh filename=...>`` names, looked for as Pinocchio looks for it (the URDF's
    folder and its parents, example-robot-data's share folder), or None when it is not on disk."""
    if not filename:
        return None
    if filename.startswith("file://"):
        candidates = [Path(filename[len("file://") :])]
    elif filename.startswith("package://"):
        relative = filename[len("package://") :]
        candidates = [Path(folder) / relative for folder in mesh_folders(urdf)]
    else:
        path = Path(filename)
        candidates = [path if path.is_absolute() else Path(urdf).resolve().parent / path]
    return next((path for path in candidates if path.is_file()), None)
