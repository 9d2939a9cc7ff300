"""Training schedules in epochs: the paper's per-robot epochs (§4.3) turned into ``lerobot-train``
steps for a dataset of any length, and the ``--config_path`` file that says so."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.resources import configs_dir

# §4.3: "The number of training epochs was set to 500 for NAO, 340 for AMIR, 400 for MH5, and 600 for LBR."
PAPER_EPOCHS = {"nao": 500, "amir": 340, "mh5": 400, "lbr": 600}
# The main job's schedule: 600 steps of 150 on the bundled demo's 299 frames.
DEMO_EPOCHS = 300
TEMPLATES = (*PAPER_EPOCHS, "demo")


def steps_per_epoch(frames: int, batch_size: int) -> int:
    """Batches in one pass over ``frames``: LeRobot's loader keeps the last, smaller batch."""
    if frames < 1 or batch_size < 1:
        raise XekbcError(f"a schedule needs frames >= 1 and a batch size >= 1, got {frames} and {batch_size}")
    return math.ceil(frames / batch_size)


@dataclass(frozen=True)
class Schedule:
    """``epochs`` over ``frames`` in batches of ``batch_size``: ``steps`` optimiser steps."""

    frames: int
    batch_size: int
    epochs: int

    @property
    def steps(self) -> int:
        return self.epochs * steps_per_epoch(self.frames, self.batch_size)

    def describe(self) -> str:
        per_epoch = steps_per_epoch(self.frames, self.batch_size)
        return (
            f"{self.frames} frames in batches of {self.batch_size}: {per_epoch} steps per epoch, "
            f"{self.epochs} epochs = {self.steps} steps"
        )


def template(name: str) -> dict:
    """The ``configs/train`` file of a paper robot (``nao``, ``amir``, ``mh5``, ``lbr``) or the demo."""
    if name not in TEMPLATES:
        raise XekbcError(f"no training template '{name}'; choose one of {', '.join(TEMPLATES)}")
    return json.loads((configs_dir() / "train" / f"xekbc_ibc_{name}.json").read_text(encoding="utf-8"))


def template_epochs(name: str) -> int:
    """The epochs a template stands for: the paper's for its robot, the main job's for ``demo``."""
    return PAPER_EPOCHS.get(name, DEMO_EPOCHS)


def training_config(
    name: str, repo_id: str, root: Path, frames: int, epochs: int | None = None, batch_size: int | None = None
) -> tuple[dict, Schedule]:
    """The template's options for the dataset ``repo_id`` at ``root``, with ``steps`` (and
    ``save_freq``) for ``epochs`` (default: the template's) over its ``frames``."""
    config = template(name)
    schedule = Schedule(frames, int(batch_size or config["batch_size"]), int(epochs or template_epochs(name)))
    config["dataset"] = {**config.get("dataset", {}), "repo_id": repo_id, "root": str(root)}
    config |= {"batch_size": schedule.batch_size, "steps": schedule.steps, "save_freq": schedule.steps}
    return config, schedule
