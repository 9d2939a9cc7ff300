"""One LeRobotDataset for several robots: every robot's episodes in one shared joint layout.

LeRobot trains on one dataset whose features are the same in every frame, so robots with different
chains (NAO's 5 joints, the iiwa's 7) are written into the layout their joint matrices share: the
joint angle matrix Q(q) (paper eq. 6), units x (roll, pitch, yaw), flattened. Every robot's matrix
is aligned (virtual fixed units, eqs. 13-20) to the merged robot with the most units, so each robot's
joints land in distinct slots of that one matrix: ``state[indices] = q`` exactly, the other slots 0.
``observation.embodiment`` tells a policy which body a frame is of (one-hot id, aligned K, joint
limits per slot), and ``meta/xekbc.json`` keeps, per robot, its joint names, its slots and mask, its
card and its own statistics (LeRobot's ``stats.json`` pools the robots). Cards with a ``[lerobot]``
table are written in their chain's radians like the others (their motors' units and gripper are not
a shared coordinate).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_builders.build import (
    BuildOptions,
    BuildReport,
    _card_names,
    _check_destinations,
    _destinations,
    _provenance,
    _write_frames,
    check_executable,
    executability,
)
from dataset_builders.card import merged_description, write_card
from dataset_builders.episodes import EpisodeOutput
from dataset_builders.schema import POSE_NAMES, episode_columns
from lerobot_xekbc import __version__
from lerobot_xekbc.datasets.reader import (
    ACTION,
    EMBODIMENT,
    ENVIRONMENT_STATE,
    EXTRA_PREFIX,
    PREVIOUS_STATE,
    PROVENANCE_FILE,
    ROBOT_ID,
    STATE,
    embodiment_vector,
    shared_vector,
)
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.alignment import align
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.kinematics.joint_matrix import AXIS_NAMES, JointMatrix
from lerobot_xekbc.outputs import OutputSet

MERGED_PREFIX = "merged_"
LAYOUT = "jam"
# The per-frame columns kept in the shared layout; the poses and human columns have one size for all.
_LAYOUT_EXTRAS = ("q_target", "q_ik", "q_jam", "q_imk")
_FIXED_EXTRAS = {
    **{f"x_{m}": POSE_NAMES for m in ("target", "ik", "jam", "imk")},
    "human_ee": ["x", "y", "z"],
}
_STAT_KEYS = (STATE, ACTION)


@dataclass(frozen=True)
class RobotSlots:
    """Where one robot's joints sit in the shared layout."""

    card: RobotCard
    index: int  # the robot's id: its position in the one-hot and in the order robots were given
    aligned: JointMatrix  # the card's K with virtual units, as many units as the layout
    virtual_units: tuple[int, ...]
    indices: tuple[int, ...]  # per chain joint, its entry of the shared vector

    @property
    def mask(self) -> np.ndarray:
        """(units * 3,) True where the robot has a joint."""
        mask = np.zeros(self.aligned.units * 3, dtype=bool)
        mask[list(self.indices)] = True
        return mask

    def scatter(self, q: np.ndarray) -> np.ndarray:
        """(T, units * 3) float32: each joint angle at its slot, 0 where the robot has no joint."""
        return shared_vector(q, self.indices, self.aligned.units * 3)


@dataclass(frozen=True)
class MergedLayout:
    """The shared joint layout of several robots and each robot's place in it."""

    reference: str  # the robot whose unit count the layout has
    units: int
    robots: dict[str, RobotSlots]

    @property
    def names(self) -> list[str]:
        """The shared vector's entry names: ``unit<u>_<axis>``."""
        return [f"unit{u + 1}_{axis}" for u in range(self.units) for axis in AXIS_NAMES]

    @property
    def embodiment_names(self) -> list[str]:
        """Names of ``observation.embodiment``: the robot one-hot, then aligned K, lower, upper per slot."""
        return (
            [f"robot_{name}" for name in self.robots]
            + [f"K_{n}" for n in self.names]
            + [f"lower_{n}" for n in self.names]
            + [f"upper_{n}" for n in self.names]
        )

    def embodiment(self, robot: str) -> np.ndarray:
        """The fixed ``observation.embodiment`` vector of ``robot`` (unbounded limits as 0)."""
        slots = self.robots[robot]
        model = slots.card.model
        return embodiment_vector(
            slots.index, len(self.robots), slots.aligned.K, slots.indices, model.lower, model.upper
        )


def merged_layout(cards: list[RobotCard]) -> MergedLayout:
    """Align every card's joint matrix to the one with the most units (the first given on a tie)."""
    reference = max(cards, key=lambda c: c.K.units)
    robots = {}
    for index, card in enumerate(cards):
        alignment = align(card.K, reference.K)
        aligned = alignment.source
        indices = tuple(unit * 3 + axis for unit, axis in aligned.slots)
        robots[card.name] = RobotSlots(card, index, aligned, alignment.source_virtual, indices)
    return MergedLayout(reference.name, reference.K.units, robots)


def merged_name(names: list[str]) -> str:
    """The ``{robot}`` of a merged dataset's repo id: ``merged_<robot>_<robot>...``."""
    return MERGED_PREFIX + "_".join(names)


def check_merge(robots: list[str], options: BuildOptions) -> None:
    """A merged dataset needs two robots and one arm each."""
    if len(robots) < 2:
        raise XekbcError(f"--merge needs at least two --robot (got {', '.join(robots) or 'none'})")
    if options.bimanual:
        raise XekbcError("--merge with --arm both: a merged dataset holds one arm per robot")


def _features(layout: MergedLayout, first: dict[str, np.ndarray], options: BuildOptions) -> dict:
    def vector(names: list[str]) -> dict:
        return {"dtype": "float32", "shape": (len(names),), "names": list(names)}

    features = {
        STATE: vector(layout.names),
        ACTION: vector(layout.names),
        PREVIOUS_STATE: vector(layout.names),
    }
    if options.environment_state:
        features[ENVIRONMENT_STATE] = vector(layout.names)
    features[EMBODIMENT] = vector(layout.embodiment_names)
    features[ROBOT_ID] = {"dtype": "int64", "shape": (1,), "names": ["robot"]}
    for name in _LAYOUT_EXTRAS:
        features[EXTRA_PREFIX + name] = vector(layout.names)
    for name, names in _FIXED_EXTRAS.items():
        features[EXTRA_PREFIX + name] = vector(names)
    human = first[EXTRA_PREFIX + "human_q"].shape[1]
    features[EXTRA_PREFIX + "human_q"] = vector([f"human_q{i + 1}" for i in range(human)])
    return features


def _robot_episodes(
    slots: RobotSlots, outputs: list[EpisodeOutput], options: BuildOptions
) -> Iterator[dict[str, np.ndarray]]:
    """The robot's own columns (its chain's radians) of every episode, as its single dataset has them."""
    for output in outputs:
        for result in output.results[slots.card.name]:
            yield episode_columns(
                result,
                slots.card.K,
                options.motion,
                options.environment_state,
                velocity_frames=options.velocity_frames,
            )


def _shared(
    layout: MergedLayout, slots: RobotSlots, own: dict[str, np.ndarray], options: BuildOptions
) -> dict[str, np.ndarray]:
    """One episode in the shared layout, with the robot's embodiment and id in every frame."""
    frames = len(own[ACTION])
    layout_keys = [STATE, ACTION, PREVIOUS_STATE, *(EXTRA_PREFIX + n for n in _LAYOUT_EXTRAS)]
    if options.environment_state:
        layout_keys.append(ENVIRONMENT_STATE)
    columns = {key: slots.scatter(own[key]) for key in layout_keys}
    columns[EMBODIMENT] = np.tile(layout.embodiment(slots.card.name), (frames, 1))
    columns[ROBOT_ID] = np.full((frames, 1), slots.index, dtype=np.int64)
    for name in [*_FIXED_EXTRAS, "human_q"]:
        columns[EXTRA_PREFIX + name] = own[EXTRA_PREFIX + name]
    return columns


def robot_statistics(episodes: list[dict[str, np.ndarray]]) -> dict[str, dict[str, list]]:
    """A robot's state and action statistics in its own joints, computed as LeRobot computes a
    dataset's (each episode's, then aggregated episode after episode), so they equal the
    ``stats.json`` of the robot's own dataset."""
    from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats

    features = {key: {"dtype": "float32"} for key in _STAT_KEYS}
    stats = None
    for columns in episodes:
        episode = compute_episode_stats({key: columns[key] for key in _STAT_KEYS}, features)
        stats = episode if stats is None else aggregate_stats([stats, episode])
    return {
        key: {name: np.asarray(value).tolist() for name, value in stats[key].items()} for key in _STAT_KEYS
    }


def _write_merged(
    layout: MergedLayout, repo_id: str, outputs: list[EpisodeOutput], root: Path, options: BuildOptions
) -> int:
    """Write the merged dataset into ``root`` (robot after robot, each robot's episodes in demo order)."""
    own = {name: list(_robot_episodes(slots, outputs, options)) for name, slots in layout.robots.items()}
    first_robot = next(iter(layout.robots))
    features = _features(layout, own[first_robot][0], options)
    episode_robots: list[str] = []

    def episodes() -> Iterator[dict[str, np.ndarray]]:
        for name, slots in layout.robots.items():
            for columns in own[name]:
                episode_robots.append(name)
                yield _shared(layout, slots, columns, options)

    fps = int(round(outputs[0].fps))
    frames = _write_frames(
        repo_id, fps, features, root, merged_name(list(layout.robots)), episodes(), options
    )
    meta = _merged_provenance(layout, outputs, options, own, episode_robots)
    (root / PROVENANCE_FILE).write_text(json.dumps(meta, indent=2))
    write_card(root, merged_description(meta, frames, fps), "cross-embodiment", tags=list(layout.robots))
    return frames


def _merged_provenance(
    layout: MergedLayout,
    outputs: list[EpisodeOutput],
    options: BuildOptions,
    own: dict[str, list[dict[str, np.ndarray]]],
    episode_robots: list[str],
) -> dict:
    """``meta/xekbc.json`` of a merged dataset: the layout, and per robot its names, slots, card and
    statistics; the demos' provenance once; which robot each episode is of."""
    robots = {}
    for name, slots in layout.robots.items():
        card = slots.card
        single = _provenance(card, outputs[0].results[name][0], outputs, options)
        single["executability"]["episodes"] = executability(outputs, name, options.motion)
        robots[name] = {
            "index": slots.index,
            "robot": single["robot"],
            "lerobot": single["lerobot"],
            "units": "radians",
            "joint_names": single["joint_names"],
            "indices": list(slots.indices),
            "mask": slots.mask.tolist(),
            "joint_limits": single["joint_limits"],
            "joint_matrix": single["joint_matrix"],
            "aligned_joint_matrix": slots.aligned.K.tolist(),
            "virtual_units": list(slots.virtual_units),
            "correspondence": single["correspondence"],
            "zero_mask": single["zero_mask"],
            "scale": single["scale"],
            "episodes": [i for i, robot in enumerate(episode_robots) if robot == name],
            "stats": robot_statistics(own[name]),
            "metrics": single["metrics"],
            "executability": single["executability"],
        }
    return {
        "lerobot_xekbc_version": __version__,
        "cross_embodiment": {
            "layout": LAYOUT,
            "reference_robot": layout.reference,
            "units": layout.units,
            "names": layout.names,
            "embodiment_names": layout.embodiment_names,
            "robots": robots,
            "episode_robots": episode_robots,
            "note": "observation.state, action, observation.xekbc_previous_state (and observation.environment_state) "
            "are each robot's joint "
            "angles (rad) in the slots of its joint matrix aligned to the reference robot's units; "
            "state[indices] are the robot's joints in chain order, the other entries 0",
        },
        "motion": options.motion,
        "velocity_frames": options.velocity_frames,
        "task": options.task_text,
        "retargeting_params": options.params.to_dict(),
        "demonstration_options": {"arm": options.arm},
        "episodes": [o.provenance for o in outputs],
    }


def write_merged_dataset(
    outputs: list[EpisodeOutput],
    robots: list[str | Path | RobotCard],
    out: Path,
    options: BuildOptions,
) -> BuildReport:
    """Write one dataset of every robot's episodes into ``out/<repo id>``, whose ``{robot}`` is
    ``merged_<robot>_...``: staged, then moved into place, or nothing."""
    loaded = [r if isinstance(r, RobotCard) else load_card(r) for r in robots]
    names = _card_names(
        [
            (str(r.name if isinstance(r, RobotCard) else r), c.name)
            for r, c in zip(robots, loaded, strict=True)
        ]
    )
    check_merge(list(names), options)
    if any(o.arms for o in outputs):
        raise XekbcError(f"{outputs[0].demo}: converted for a pair of arms; a merged dataset holds one arm")
    layout = merged_layout(loaded)
    name = merged_name(list(names))
    _check_destinations([name], out, options)
    repo_ids, destinations = _destinations([name], out, options)
    check_executable(outputs, list(names), options)
    options = options.at_rate(int(round(outputs[0].fps))) if outputs else options
    report = BuildReport(
        repo_ids=repo_ids, episodes=len(loaded) * sum(len(o.segment_frames) for o in outputs)
    )
    with OutputSet() as staged:
        report.frames[name] = _write_merged(
            layout, repo_ids[name], outputs, staged.stage(destinations[name]), options
        )
        staged.commit()
    report.datasets = dict(destinations)
    return report
