"""Result files of ``sim-eval``, each written whole through :mod:`lerobot_xekbc.outputs`."""

from __future__ import annotations

from lerobot_xekbc.outputs import atomic_output, write_json, write_with

__all__ = ["atomic_output", "write_json", "write_with"]
