"""A robot outside a cross-embodiment policy's set, made ready for a fine-tune on its own dataset.

The robot's episodes (its own dataset, already executable) are written in the policy's shared joint
layout, placed as ``datasets.placement`` places it (its joints at their entries, a body that names
none of the set's robots), and the policy is copied with its statistics extended by the robot's row
(``policy.normalisation.fit_placed_robot``): ``lerobot-train --policy.path=OUT/policy
--dataset.root=OUT/dataset`` then fine-tunes it, and ``xekbc sim-eval --zero-shot`` drives the robot
with the copy (zero-shot) or with the fine-tuned checkpoint.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dataset_builders.build import BuildOptions, _write_frames
from dataset_builders.card import write_card
from lerobot_xekbc import __version__
from lerobot_xekbc.datasets import (
    ACTION,
    ENVIRONMENT_STATE,
    PREVIOUS_STATE,
    PROVENANCE_FILE,
    STATE,
    DatasetInfo,
    read_frames,
    read_info,
)
from lerobot_xekbc.datasets.placement import PlacedRobot, place_robot
from lerobot_xekbc.datasets.reader import EMBODIMENT, PLACED_KEY, ROBOT_ID
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits
from lerobot_xekbc.outputs import OutputSet, safe_child
from lerobot_xekbc.policy.normalisation import fit_placed_robot, units_of
from lerobot_xekbc.policy.processor_steps import statistics_steps
from lerobot_xekbc.policy.processor_xekbc_ibc import check_velocity_frames, noise_at_rate
from lerobot_xekbc.sim.checkpoint import CheckpointInfo, check_policy_rate, read_checkpoint

PLACED_PREFIX = "placed_"


@dataclass
class PlacedReport:
    """What ``place_for_fine_tune`` wrote."""

    robot: str
    repo_id: str
    dataset: Path
    policy: Path
    frames: int
    episodes: int
    free: list[str] = field(default_factory=list)  # the robot's joints without an entry (held still)


def _policy_steps(info: CheckpointInfo):  # noqa: ANN202
    """The checkpoint's pre/post-processors, loaded with LeRobot's own code."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    config = PreTrainedConfig.from_pretrained(info.path)
    pre, post = make_pre_post_processors(config, pretrained_path=str(info.path))
    return config, pre, post


def _columns(
    place: PlacedRobot, frames: dict[str, np.ndarray], units: DatasetUnits, episode: int, row: int, env: bool
) -> dict[str, np.ndarray]:
    """One episode of the robot's frames in the shared layout, with its body and row in every frame."""
    own = frames["episode_index"] == episode
    columns = {
        key: place.shared(units.to_chain(frames[key][own])).astype(np.float32)
        for key in (STATE, ACTION, PREVIOUS_STATE)
    }
    if env:
        columns[ENVIRONMENT_STATE] = columns[STATE].copy()
    count = int(own.sum())
    columns[EMBODIMENT] = np.tile(place.embodiment.astype(np.float32), (count, 1))
    columns[ROBOT_ID] = np.full((count, 1), row, dtype=np.int64)
    return columns


def place_for_fine_tune(policy: Path, dataset: Path, out: Path, force: bool = False) -> PlacedReport:
    """Write ``out/dataset/local/xekbc_placed_<robot>`` (the robot's episodes in the policy's layout)
    and ``out/policy`` (the checkpoint, its statistics extended by the robot's row): staged, then
    moved into place, or nothing."""
    info = read_checkpoint(policy)
    if not info.robots or info.dataset_root is None:
        raise XekbcError(
            f"{info.path}: placing a robot needs a policy trained on a cross-embodiment dataset found on this "
            f"machine (xekbc build-dataset --merge); this one was trained on {info.describe()}"
        )
    own = read_info(dataset)
    if own.cross_embodiment:
        raise XekbcError(f"{dataset}: a cross-embodiment dataset; pass the robot's own dataset")
    if own.robot is None:
        raise XekbcError(f"{dataset / PROVENANCE_FILE}: not found; the robot's own dataset is built by xekbc")
    card = load_card(own.robot)
    if card.name in info.robots:
        raise XekbcError(
            f"{info.path}: robot '{card.name}' is one of the policy's robots ({', '.join(info.robots)}); "
            "placing is for a robot outside its set"
        )
    check_policy_rate(info, own.fps, f"{dataset}")
    merged = read_info(info.dataset_root)
    place = place_robot(merged.cross_embodiment, card, str(info.dataset_root))
    config, pre, post = _policy_steps(info)
    check_velocity_frames(config, own)
    steps = statistics_steps(pre, post)
    statistics = steps[0].statistics if steps else None
    if statistics is None or statistics.robots != len(info.robots):
        raise XekbcError(
            f"{info.path}: its processors do not hold one statistics row per robot of its set "
            f"({len(info.robots)}); it is not an xekbc_ibc policy of the merged dataset, or already has a "
            "placed robot's row"
        )
    row = fit_placed_robot(own, place, noise_at_rate(config, own), config.bound_margin)
    extended = statistics.with_row(row).state_dict()
    for step in steps:
        step.load_state_dict(extended)

    env = ENVIRONMENT_STATE in merged.features
    units = units_of(own)
    frames = read_frames(own, (STATE, ACTION, PREVIOUS_STATE))
    episodes = sorted({int(e) for e in frames["episode_index"]})
    name = f"{PLACED_PREFIX}{card.name}"
    repo_id = f"local/xekbc_{name}"
    destination = safe_child(out / "dataset", repo_id, "repo id", parts=2)
    policy_out = out / "policy"
    existing = [str(p) for p in (destination, policy_out) if p.exists()]
    if existing and not force:
        raise XekbcError(f"{', '.join(existing)} already exist; pass --force to replace them")
    features = {
        key: dict(merged.features[key])
        for key in (
            STATE,
            ACTION,
            PREVIOUS_STATE,
            *((ENVIRONMENT_STATE,) if env else ()),
            EMBODIMENT,
            ROBOT_ID,
        )
    }
    for feature in features.values():
        feature["shape"] = tuple(feature["shape"])
    provenance = _provenance(merged.provenance, own, card.name, place, info, len(info.robots))
    task = str(own.provenance.get("task") or "")
    with OutputSet() as staged:
        root = staged.stage(destination)
        written = _write_frames(
            repo_id,
            int(round(own.fps)),
            features,
            root,
            name,
            (_columns(place, frames, units, e, len(info.robots), env) for e in episodes),
            BuildOptions(task=task) if task else BuildOptions(),
        )
        (root / PROVENANCE_FILE).write_text(json.dumps(provenance, indent=2))
        write_card(
            root, _description(card.name, info, written, own.fps), "cross-embodiment", tags=[card.name]
        )
        folder = staged.stage(policy_out)
        shutil.copytree(info.path, folder)
        pre.save_pretrained(folder)
        post.save_pretrained(folder)
        staged.commit()
    free = [place.joint_names[j] for j in place.free]
    return PlacedReport(card.name, repo_id, destination, policy_out, written, len(episodes), free)


def _provenance(
    merged: dict, own: DatasetInfo, robot: str, place: PlacedRobot, info: CheckpointInfo, row: int
) -> dict:
    """``meta/xekbc.json``: the policy's layout as its merged dataset states it (its set's robots,
    whose frames are not here), and where the placed robot sits."""
    layout = dict(merged["cross_embodiment"])
    layout["robots"] = {n: dict(r, episodes=[]) for n, r in layout["robots"].items()}
    layout["episode_robots"] = []
    return {
        "lerobot_xekbc_version": __version__,
        "cross_embodiment": layout,
        PLACED_KEY: {
            "robot": robot,
            "row": row,
            "joint_names": list(place.joint_names),
            "placed": list(place.placed),
            "indices": list(place.indices),
            "free": list(place.free),
            "embodiment": place.embodiment.tolist(),
            "source_dataset": str(own.root),
            "policy": str(info.path),
            "joint_limits": own.provenance.get("joint_limits"),
            "executability": own.provenance.get("executability"),
        },
        "motion": own.provenance.get("motion"),
        "velocity_frames": own.velocity_frames,
        "task": own.provenance.get("task"),
        "episodes": own.provenance.get("episodes"),
    }


def _description(robot: str, info: CheckpointInfo, frames: int, fps: float) -> str:
    return (
        f"Robot `{robot}`'s episodes ({frames} frames at {fps:g} fps) in the shared joint layout of the "
        f"cross-embodiment policy `{info.path}` ({', '.join(info.robots or {})}), for a fine-tune with "
        "`lerobot-train --policy.path=...`: its joints at their entries of `observation.state` / `action`, "
        "0 elsewhere; `observation.embodiment` names none of the set's robots."
    )
