"""Read back what a saved Rerun recording's blueprint and series styles say."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun.experimental as rx


@dataclass
class View:
    kind: str  # '3D', 'TimeSeries', ...
    name: str | None
    origin: str
    eye_position: np.ndarray | None = None
    eye_target: np.ndarray | None = None
    eye_up: np.ndarray | None = None


def _first(value: object) -> object:
    while isinstance(value, list) and len(value) == 1:
        value = value[0]
    return value


def _components(reader: rx.RrdReader, store: rx.StoreEntry | None = None) -> dict[str, dict[str, object]]:
    """Entity path -> component column -> its last value, for one store of the file."""
    out: dict[str, dict[str, object]] = {}
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        entry = out.setdefault(str(chunk.entity_path), {})
        for name in batch.schema.names:
            if ":" in name:
                values = [v for v in batch.column(name).to_pylist() if v is not None]
                if values:
                    entry[name] = values[-1]
    return out


def blueprint_count(path: str | Path) -> int:
    """How many blueprints the file holds."""
    return len(rx.RrdReader(str(path)).blueprints())


def views(path: str | Path) -> list[View]:
    """The views of the file's (first) blueprint, with their eye controls when set."""
    reader = rx.RrdReader(str(path))
    store = reader.blueprints()[0]
    entities = _components(reader, store)
    found = []
    for entity, columns in entities.items():
        if "ViewBlueprint:class_identifier" not in columns:
            continue
        eye = entities.get(f"{entity}/EyeControls3D", {})
        vector = {
            k: np.array(_first(eye[f"EyeControls3D:{k}"]), float)
            for k in ("position", "look_target", "eye_up")
            if f"EyeControls3D:{k}" in eye
        }
        found.append(
            View(
                kind=str(_first(columns["ViewBlueprint:class_identifier"])),
                name=_first(columns.get("ViewBlueprint:display_name")),
                origin=str(_first(columns.get("ViewBlueprint:space_origin", "/"))),
                eye_position=vector.get("position"),
                eye_target=vector.get("look_target"),
                eye_up=vector.get("eye_up"),
            )
        )
    return found


def series_style(path: str | Path, entity: str) -> tuple[tuple[int, int, int] | None, str | None]:
    """The (RGB colour, legend name) a recording gives the time series at ``entity``."""
    columns = _components(rx.RrdReader(str(path))).get(entity if entity.startswith("/") else f"/{entity}", {})
    packed = _first(columns.get("SeriesLines:colors"))
    color = None if packed is None else ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)
    return color, _first(columns.get("SeriesLines:names"))
