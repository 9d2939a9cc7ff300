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
# The epochs of configs/train/xekbc_ibc_ROBOT.json: the paper's, but AMIR's 500 (with 340 its
# MLP-energy policy followed in 2 of 3 training seeds, with 500 in 3 of 3; docs/policy.md); and the
# SO-101's (the demo's options with three times its state noise), the demo's epochs with its file's
# 1,200 steps as the floor (``training_config``): at least 1,200 updates whatever the length. On the
# bundled demo 600 steps followed in 2 of 3 training seeds and 1,200 in 3 of 3; on five real-looking
# takes of 479 frames 1,200 steps (300 epochs) in 15 of 15 and 2,400 in 13 of 15 (docs/simulation.md).
TEMPLATE_EPOCHS = PAPER_EPOCHS | {"amir": 500, "so101": DEMO_EPOCHS}
TEMPLATES = (*TEMPLATE_EPOCHS, "demo")
# What a template's policy takes on a dataset built with a velocity over several frames (``xekbc
# build-dataset``'s defaults for a capture), unless the template says otherwise. The clock carries the
# motion through slow turns (58 of 60 real-looking takes follow against 43), where on the bundled demo
# built as the paper (a one-frame velocity) it made the demo policy's own-action rollout worse
# (docs/policy.md, "A clock through slow turns"). The average of the energy's weights took the paper
# robots' policies on those takes from 117 to 120 of 120 (docs/policy.md, "A reference at the speed limit").
CAPTURE_OPTIONS: dict[str, dict[str, object]] = {
    "demo": {"clock_input": True, "ema_decay": 0.99},
    "so101": {"clock_input": True},
}
CLOCKED_TEMPLATES = tuple(name for name, options in CAPTURE_OPTIONS.items() if options.get("clock_input"))


def steps_per_epoch(frames: int, batch_size: int) -> int:
    """Batches in one pass over ``frames``: LeRobot's loader keeps the last, smaller batch."""
    if frames < 1 or batch_size < 1:
        raise XekbcError(f"a schedule needs frames >= 1 and a batch size >= 1, got {frames} and {batch_size}")
    return math.ceil(frames / batch_size)


@dataclass(frozen=True)
class Schedule:
    """``epochs`` over ``frames`` in batches of ``batch_size``, and at least ``min_steps``: ``steps``
    optimiser steps. The floor keeps a short capture from getting fewer updates than the template's
    own dataset (300 epochs of a 99-frame capture are 300 steps, and those policies did not follow)."""

    frames: int
    batch_size: int
    epochs: int
    min_steps: int = 0

    @property
    def epoch_steps(self) -> int:
        """The steps of ``epochs`` passes over the frames."""
        return self.epochs * steps_per_epoch(self.frames, self.batch_size)

    @property
    def steps(self) -> int:
        return max(self.epoch_steps, self.min_steps)

    def describe(self) -> str:
        per_epoch = steps_per_epoch(self.frames, self.batch_size)
        text = (
            f"{self.frames} frames in batches of {self.batch_size}: {per_epoch} steps per epoch, "
            f"{self.epochs} epochs = {self.epoch_steps} steps"
        )
        if self.steps > self.epoch_steps:
            text += f", raised to the template's {self.steps} (as many updates as on its own dataset)"
        return text


def template_path(name: str) -> Path:
    """configs/train/xekbc_ibc_NAME.json of a template in ``TEMPLATES``."""
    if name not in TEMPLATES:
        raise XekbcError(f"no training template '{name}'; choose one of {', '.join(TEMPLATES)}")
    return configs_dir() / "train" / f"xekbc_ibc_{name}.json"


def template_for(robot: str) -> str:
    """The template a dataset of ``robot`` starts from: its own when it has one, else the demo's."""
    return robot if robot in TEMPLATE_EPOCHS else "demo"


def template(name: str) -> dict:
    """The ``configs/train`` file of a robot with its own (the paper's four, the SO-101) or the demo."""
    return json.loads(template_path(name).read_text(encoding="utf-8"))


def template_epochs(name: str) -> int:
    """The epochs a template stands for: its robot's (``TEMPLATE_EPOCHS``), the main job's for ``demo``."""
    return TEMPLATE_EPOCHS.get(name, DEMO_EPOCHS)


def training_config(
    name: str,
    repo_id: str,
    root: Path,
    frames: int,
    epochs: int | None = None,
    batch_size: int | None = None,
    velocity_frames: int = 1,
) -> tuple[dict, Schedule]:
    """The template's options for the dataset ``repo_id`` at ``root``, with ``steps`` (and
    ``save_freq``) for ``epochs`` over its ``frames``; by default the template's epochs, and then no
    fewer steps than the template's own (a short capture). A dataset whose previous-state column
    holds q_(t-k), ``velocity_frames`` k > 1, sets the policy's velocity span to it, and gives the
    policy the template's ``CAPTURE_OPTIONS`` (unless the template says)."""
    config = template(name)
    if velocity_frames > 1 and config["policy"].get("previous_state", "column") == "column":
        config["policy"]["velocity_frames"] = velocity_frames
        for key, value in CAPTURE_OPTIONS.get(name, {}).items():
            config["policy"].setdefault(key, value)
    floor = int(config["steps"]) if epochs is None else 0
    schedule = Schedule(
        frames, int(batch_size or config["batch_size"]), int(epochs or template_epochs(name)), floor
    )
    config["dataset"] = {**config.get("dataset", {}), "repo_id": repo_id, "root": str(root)}
    config |= {"batch_size": schedule.batch_size, "steps": schedule.steps, "save_freq": schedule.steps}
    return config, schedule
