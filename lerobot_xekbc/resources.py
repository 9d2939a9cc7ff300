"""Locate the bundled robot descriptions and configuration files.

A wheel carries ``robots/`` and ``configs/`` inside the package (``lerobot_xekbc/_data``); an
editable checkout keeps them at the repository root. Both layouts resolve to the same names.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    for candidate in (_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"the bundled '{name}/' folder was found neither in {_PACKAGE_DIR / '_data'} (installed wheel) "
        f"nor in {_PACKAGE_DIR.parent} (source checkout); reinstall lerobot_policy_xekbc"
    )


def robots_dir() -> Path:
    """Folder holding the project's URDF files."""
    return _data_dir("robots")


def configs_dir() -> Path:
    """Folder holding robot cards, training configurations and the demo configuration."""
    return _data_dir("configs")


def robot_cards_dir() -> Path:
    """Folder holding one ``<name>.toml`` robot card per robot."""
    return configs_dir() / "robots"


def demos_dir() -> Path:
    """Folder holding the bundled demonstrations."""
    return _PACKAGE_DIR / "skeleton" / "demos"


def bundled_demo() -> Path:
    """The bundled right-arm circle demonstration (an OpenPose 3D folder, 300 frames at 30 fps)."""
    return demos_dir() / "circle"


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data`` package (public URDFs)."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        raise FileNotFoundError("the example-robot-data package is not installed") from None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not folder.is_dir():
        raise FileNotFoundError(f"example-robot-data is installed but {folder} does not exist")
    return folder
