"""Read a Rerun recording back: rows and frame indices per entity path."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun.experimental as rx


def entity_frames(path: str | Path, timeline: str = "frame") -> dict[str, np.ndarray]:
    """Entity path -> sorted indices logged on ``timeline`` (empty for static data)."""
    frames: dict[str, list[int]] = defaultdict(list)
    for chunk in rx.RrdReader(str(path)).stream().to_chunks():
        entity = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        if timeline in batch.schema.names:
            frames[entity].extend(int(v) for v in batch.column(timeline).to_pylist() if v is not None)
        else:
            frames.setdefault(entity, [])
    return {entity: np.array(sorted(values)) for entity, values in frames.items()}


def column_values(path: str | Path, entity: str, component: str) -> list:
    """All values of one component column (e.g. 'Scalars:scalars') of an entity, in frame order."""
    rows = []
    for chunk in rx.RrdReader(str(path)).stream().to_chunks():
        if str(chunk.entity_path) != entity:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        column = next((n for n in names if n.endswith(component)), None)
        if column is None:
            continue
        frame = batch.column("frame").to_pylist() if "frame" in names else [0] * batch.num_rows
        rows.extend(zip(frame, batch.column(column).to_pylist(), strict=True))
    return [value for _, value in sorted(rows, key=lambda r: r[0])]
