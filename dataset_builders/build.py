"""Build one LeRobotDataset per robot from many demonstrations, all or nothing.

Repo ids are checked (exactly 'owner/name', inside ``out``, one per robot) before any work. All demos
are converted first (in parallel processes when asked); then every robot's dataset is written into a
hidden staging folder beside its destination, and only when all are complete are they moved into place
(``lerobot_xekbc.outputs``). An error or an interruption leaves no dataset behind, and an existing
dataset is kept unless ``force``, in which case it is replaced only by a complete new one.

With ``bimanual`` both of the demonstrator's arms are retargeted and each robot gets one dataset for
a pair of its arms, named as LeRobot's bimanual robots name theirs (``left_<motor>.pos``, then
``right_<motor>.pos``; ``left_<joint>`` / ``right_<joint>`` for a card without ``[lerobot]``), its
repo id's ``{robot}`` being ``bi_<card name>``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from dataset_builders.card import dataset_description, write_card
from dataset_builders.episodes import EpisodeJob, EpisodeOutput, convert
from dataset_builders.inputs import expand_inputs
from dataset_builders.schema import (
    bimanual_columns,
    bimanual_features,
    dataset_features,
    episode_columns,
    velocity_frames_at,
)
from lerobot_xekbc import __version__
from lerobot_xekbc.datasets import PROVENANCE_FILE
from lerobot_xekbc.demonstration import DemonstrationOptions
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.kinematics.lerobot_spec import BIMANUAL_ARMS, BIMANUAL_PREFIX
from lerobot_xekbc.outputs import OutputSet, clean_stale, first_collision, repo_id_parts, safe_child
from lerobot_xekbc.retarget.executability import infeasibilities
from lerobot_xekbc.retarget.jumps import end_effector_jumps
from lerobot_xekbc.retarget.result import METHODS, RetargetResult
from lerobot_xekbc.retarget.retarget import RetargetParams
from lerobot_xekbc.video_backend import video_backend

DEFAULT_REPO_ID = "local/xekbc_{robot}"
DEFAULT_TASK = "imitate the demonstrated right-arm motion"
# The task of every frame when none is given, by the demonstrator's arm ("both": a pair of arms).
ARM_TASKS = {
    "right": DEFAULT_TASK,
    "left": "imitate the demonstrated left-arm motion",
    "both": "imitate the demonstrated two-arm motion",
}


class DatasetExistsError(XekbcError, FileExistsError):
    """The destination of a dataset already exists and ``force`` was not given."""


@dataclass(frozen=True)
class BuildOptions:
    """How demonstrations become datasets. The defaults are the paper's (4 Hz, q_(t-1)); ``xekbc
    build-dataset``'s are a cut-off chosen from the capture and a velocity over 0.4 s."""

    repo_id: str = DEFAULT_REPO_ID  # pattern with {robot}
    fps: int | None = None  # resample to this rate (default: the demo's own)
    task: str = DEFAULT_TASK
    motion: str = "imk"  # which q trajectory becomes observation.state / action
    segments: tuple[tuple[float, float], ...] = ()  # episodes per demo, in seconds; () = whole demo
    environment_state: bool = False  # also store q_t as observation.environment_state
    num_workers: int = 1
    force: bool = False
    skip_bad: bool = False
    allow_infeasible: bool = False  # write motions a robot cannot execute (limits, speed, collisions)
    progress: bool = True
    demo_options: DemonstrationOptions = field(default_factory=DemonstrationOptions)
    params: RetargetParams = field(default_factory=RetargetParams)
    bimanual: bool = False  # both arms, one dataset per robot for a pair of its arms
    merge: bool = False  # one cross-embodiment dataset of every robot (dataset_builders.merged)
    velocity_frames: int | str = 1  # previous-state column q_(t-k): k, or "auto" (schema.velocity_frames_at)

    @property
    def arm(self) -> str:
        """The demonstrator's arm the datasets are of: ``right``, ``left`` or ``both``."""
        return "both" if self.bimanual else self.demo_options.arm

    @property
    def task_text(self) -> str:
        """The task of every frame: ``task``, or when it is the default, the default for the arm."""
        return ARM_TASKS[self.arm] if self.task == DEFAULT_TASK else self.task

    def at_rate(self, fps: float) -> BuildOptions:
        """These options with ``velocity_frames`` as frames at ``fps`` (``auto`` resolved)."""
        return replace(self, velocity_frames=velocity_frames_at(self.velocity_frames, fps))

    def dataset_name(self, card_name: str) -> str:
        """The name of a card's dataset (``{robot}`` of the repo id): ``bi_<card>`` for a pair of arms."""
        return f"{BIMANUAL_PREFIX}{card_name}" if self.bimanual else card_name


@dataclass
class BuildReport:
    """What was written and what was skipped."""

    datasets: dict[str, Path] = field(default_factory=dict)  # robot -> dataset root
    repo_ids: dict[str, str] = field(default_factory=dict)
    episodes: int = 0
    frames: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)  # demo -> reason
    jumps: dict[str, list[str]] = field(default_factory=dict)  # robot -> where its motion jumps


def repo_id_for(pattern: str, robot: str) -> str:
    """The repo id of one robot's dataset: ``pattern`` with ``{robot}`` filled in, exactly 'owner/name'."""
    try:
        repo_id = pattern.format(robot=robot)
    except KeyError as error:
        raise XekbcError(
            f"repo id pattern '{pattern}': unknown field {{{error.args[0]}}}; the only field is {{robot}}"
        ) from None
    except (IndexError, ValueError) as error:
        reason = "positional fields are not allowed" if isinstance(error, IndexError) else str(error)
        raise XekbcError(f"repo id pattern '{pattern}': {reason}; the only field is {{robot}}") from None
    repo_id_parts(repo_id, "repo id", f"from the pattern '{pattern}'")
    return repo_id


def _convert_all(jobs: list[EpisodeJob], options: BuildOptions) -> tuple[list[EpisodeOutput], dict[str, str]]:
    outputs: dict[str, EpisodeOutput] = {}
    failures: dict[str, str] = {}
    progress = None
    if options.progress:
        from tqdm.auto import tqdm

        progress = tqdm(total=len(jobs), desc="retargeting demos", unit="demo")
    try:
        if options.num_workers <= 1:
            for job in jobs:
                try:
                    outputs[job.demo] = convert(job)
                except (XekbcError, ValueError) as err:
                    failures[job.demo] = str(err)
                    if not options.skip_bad:
                        break
                if progress:
                    progress.update()
        else:
            with ProcessPoolExecutor(max_workers=options.num_workers) as pool:
                futures = {pool.submit(convert, job): job for job in jobs}
                for future in as_completed(futures):
                    job = futures[future]
                    try:
                        outputs[job.demo] = future.result()
                    except (XekbcError, ValueError) as err:
                        failures[job.demo] = str(err)
                        if not options.skip_bad:
                            for other in futures:
                                other.cancel()
                            break
                    if progress:
                        progress.update()
    finally:
        if progress:
            progress.close()
    if failures and not options.skip_bad:
        demo, reason = next(iter(failures.items()))
        raise XekbcError(f"{demo}: {reason}" if demo not in reason else reason)
    return [outputs[job.demo] for job in jobs if job.demo in outputs], failures


def _write_dataset(
    card: RobotCard, repo_id: str, outputs: list[EpisodeOutput], root: Path, options: BuildOptions
) -> int:
    """Write one robot's dataset into ``root`` (which must not exist); returns its frame count."""
    robot = card.name
    first = outputs[0].results[robot][0]
    features = dataset_features(first, card.K, options.environment_state, card.lerobot)

    def episodes() -> Iterator[dict[str, np.ndarray]]:
        for output in outputs:
            for segment, result in enumerate(output.results[robot]):
                yield episode_columns(
                    result,
                    card.K,
                    options.motion,
                    options.environment_state,
                    card.lerobot,
                    card.lerobot_order,
                    output.opening(segment),
                    options.velocity_frames,
                )

    robot_type = card.name if card.lerobot is None else card.lerobot.robot_name
    fps = int(round(outputs[0].fps))
    frames = _write_frames(repo_id, fps, features, root, robot_type, episodes(), options)
    meta = _provenance(card, first, outputs, options)
    meta["executability"]["episodes"] = executability(outputs, robot, options.motion)
    (root / PROVENANCE_FILE).write_text(json.dumps(meta, indent=2))
    write_card(root, dataset_description(meta, frames, fps), robot)
    return frames


def _write_bimanual_dataset(
    card: RobotCard, repo_id: str, outputs: list[EpisodeOutput], root: Path, options: BuildOptions
) -> int:
    """Write the dataset of a pair of ``card``'s arms into ``root``; returns its frame count."""
    robot = card.name
    firsts = {arm: outputs[0].arms[arm].results[robot][0] for arm in BIMANUAL_ARMS}
    features = bimanual_features(firsts, card.K, options.environment_state, card.lerobot)

    def episodes() -> Iterator[dict[str, np.ndarray]]:
        for output in outputs:
            for segment in range(len(output.segment_frames)):
                yield bimanual_columns(
                    {
                        arm: episode_columns(
                            output.arms[arm].results[robot][segment],
                            card.K,
                            options.motion,
                            options.environment_state,
                            card.lerobot,
                            card.lerobot_order,
                            output.arms[arm].opening(segment),
                            options.velocity_frames,
                        )
                        for arm in BIMANUAL_ARMS
                    }
                )

    name = options.dataset_name(robot)
    robot_type = name if card.lerobot is None else card.lerobot.bimanual_robot_name
    fps = int(round(outputs[0].fps))
    frames = _write_frames(repo_id, fps, features, root, robot_type, episodes(), options)
    meta = _provenance(card, firsts[BIMANUAL_ARMS[0]], outputs, options)
    meta["bimanual"] = {
        "arms": list(BIMANUAL_ARMS),
        "robot_type": robot_type,
        "names": features["observation.state"]["names"],
        "scale": {arm: firsts[arm].scale for arm in BIMANUAL_ARMS},
        "note": "each arm is the robot card's arm; the left is driven by the demonstrator's left arm "
        "mirrored into a right arm, in the card's own joint angles",
    }
    meta["metrics"] = [
        {arm: {m: r.metrics()[m] for m in METHODS} for arm, r in zip(BIMANUAL_ARMS, results, strict=True)}
        for o in outputs
        for results in zip(*(o.arms[arm].results[robot] for arm in BIMANUAL_ARMS), strict=True)
    ]
    meta["executability"]["episodes"] = {
        arm: executability([o.arms[arm] for o in outputs], robot, options.motion) for arm in BIMANUAL_ARMS
    }
    (root / PROVENANCE_FILE).write_text(json.dumps(meta, indent=2))
    write_card(root, dataset_description(meta, frames, fps), name)
    return frames


def _write_frames(
    repo_id: str,
    fps: int,
    features: dict,
    root: Path,
    robot_type: str,
    episodes: Iterable[dict[str, np.ndarray]],
    options: BuildOptions,
) -> int:
    """Create the LeRobotDataset in ``root`` and add every episode's columns; returns the frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset.create(
        repo_id,
        fps,
        features,
        root=root,
        robot_type=robot_type,
        use_videos=False,
        video_backend=video_backend(features),
    )
    frames = 0
    try:
        for columns in episodes:
            for t in range(len(columns["action"])):
                dataset.add_frame(
                    {key: value[t] for key, value in columns.items()} | {"task": options.task_text}
                )
            dataset.save_episode()
            frames += len(columns["action"])
    finally:
        # Close LeRobot's writers now: left to garbage collection, they would write metadata into
        # the staging folder after it has been removed.
        dataset.finalize()
    return frames


def _provenance(
    card: RobotCard, first: RetargetResult, outputs: list[EpisodeOutput], options: BuildOptions
) -> dict:
    """``meta/xekbc.json`` of a dataset: the robot, its chain, the retargeting and every episode."""
    robot = card.name
    return {
        "lerobot_xekbc_version": __version__,
        "robot": {
            "name": card.name,
            "title": card.title,
            "urdf": card.urdf.name,
            "base_link": card.base_link,
            "tip_link": card.tip_link,
            "source": card.source,
        },
        "lerobot": None if card.lerobot is None else card.lerobot.to_dict(),
        "joint_names": list(first.joint_names),
        "joint_limits": {
            "lower": first.lower.tolist(),
            "upper": first.upper.tolist(),
            "velocity": card.model.velocity_limit.tolist(),
        },
        "joint_matrix": card.K.K.tolist(),
        "correspondence": [list(pair) for pair in first.correspondence],
        "zero_mask": first.mask.tolist(),
        "scale": first.scale,
        "motion": options.motion,
        "velocity_frames": options.velocity_frames,
        "task": options.task_text,
        "retargeting_params": options.params.to_dict(),
        "demonstration_options": asdict(options.demo_options) | {"arm": options.arm},
        "episodes": [o.provenance for o in outputs],
        "metrics": [
            {method: result.metrics()[method] for method in METHODS}
            for o in outputs
            for result in o.results.get(robot, [])
        ],
        "executability": {
            "motion": options.motion,
            "allowed_infeasible": options.allow_infeasible,
            "episodes": [],
        },
    }


def _card_names(cards: list[tuple[str, str]]) -> dict[str, str]:
    """Card name -> how it was given; two robots given with the same card name are refused."""
    collision = first_collision(cards)
    if collision:
        first, second, name = collision
        raise XekbcError(
            f"robots '{first}' and '{second}' are both the robot card '{name}'; give each robot once"
        )
    return {name: spec for spec, name in cards}


def build_datasets(
    inputs: list[str | Path], robots: list[str], out: Path, options: BuildOptions = BuildOptions()
) -> BuildReport:
    """Convert every demo in ``inputs`` for every robot into ``out/<repo_id>``."""
    if options.motion not in METHODS:
        raise XekbcError(f"motion must be one of {', '.join(METHODS)}, not '{options.motion}'")
    velocity_frames_at(options.velocity_frames, 1.0)  # a bad value fails before any work
    _check_bimanual(options)
    specs = _card_names(
        [(str(robot), load_card(robot).name) for robot in robots]
    )  # bad robots fail before any work
    if options.merge:
        from dataset_builders.merged import check_merge, merged_name

        check_merge(list(specs), options)
        _check_destinations([merged_name(list(specs))], out, options)
    else:
        _check_destinations([options.dataset_name(name) for name in specs], out, options)
    demos = expand_inputs(inputs)
    jobs = [
        EpisodeJob(
            str(d),
            tuple(specs.values()),
            options.fps,
            options.segments,
            options.demo_options,
            options.params,
            options.bimanual,
        )
        for d in demos
    ]
    outputs, skipped = _convert_all(jobs, options)
    if not outputs:
        raise XekbcError(
            f"no demonstration could be converted: {'; '.join(f'{d}: {r}' for d, r in skipped.items())}"
        )
    if options.merge:
        from dataset_builders.merged import write_merged_dataset

        report = write_merged_dataset(outputs, list(specs.values()), out, options)
    else:
        report = write_datasets(outputs, list(specs.values()), out, options)
    report.skipped = skipped
    report.jumps = motion_jumps(outputs, list(specs), options.motion)
    return report


def _check_bimanual(options: BuildOptions) -> None:
    """A pair of arms shares its frames: retiming, which slows each arm by its own factor, is refused."""
    if options.bimanual and options.params.retime:
        raise XekbcError(
            "--retime with both arms: each arm would be slowed by its own factor and the two would no "
            "longer share their frames; retime one arm at a time (--arm left, --arm right)"
        )


def _destinations(
    names: list[str], out: Path, options: BuildOptions
) -> tuple[dict[str, str], dict[str, Path]]:
    """Each robot's repo id and dataset folder inside ``out``; two robots sharing one are refused."""
    repo_ids = {name: repo_id_for(options.repo_id, name) for name in names}
    collision = first_collision(repo_ids.items())
    if collision:
        first, second, repo_id = collision
        raise XekbcError(
            f"robots '{first}' and '{second}' would both be written to the dataset {repo_id} "
            f"(repo id pattern '{options.repo_id}'); put {{robot}} in the pattern"
        )
    return repo_ids, {name: safe_child(out, repo_ids[name], "repo id", parts=2) for name in names}


def _check_destinations(names: list[str], out: Path, options: BuildOptions) -> None:
    destinations = _destinations(names, out, options)[1].values()
    for parent in {path.parent for path in destinations}:
        clean_stale(parent)  # a dataset a killed run had moved aside is put back before it is looked for
    existing = [str(path) for path in destinations if path.exists()]
    if existing and not options.force:
        raise DatasetExistsError(f"{', '.join(existing)} already exist; pass force (--force) to replace them")


def executability(outputs: list[EpisodeOutput], robot: str, motion: str) -> list[list[str]]:
    """Per episode of ``robot``, what its ``motion`` asks that the robot cannot do (empty: executable)."""
    return [
        [str(problem) for problem in infeasibilities(result, motion)]
        for o in outputs
        for result in o.results[robot]
    ]


@dataclass(frozen=True)
class EpisodeResult:
    """One episode's retargeting for one robot (one arm of a pair), and where it comes from."""

    demo: str
    episode: int
    start: int  # the demo frame it starts at
    arm: str | None  # the arm of a pair or a left arm, None for a single right arm
    result: RetargetResult


def episode_results(outputs: list[EpisodeOutput], robot: str) -> Iterator[EpisodeResult]:
    """Every episode of ``robot`` in dataset order, each arm of a pair in turn."""
    episode = 0
    for output in outputs:
        for arm, arm_output in output.by_arm().items():
            spans = zip(arm_output.segment_frames, arm_output.results[robot], strict=True)
            for segment, ((start, _), result) in enumerate(spans):
                named = arm if output.arms or arm != "right" else None
                yield EpisodeResult(output.demo, episode + segment, start, named, result)
        episode += len(output.segment_frames)


def motion_jumps(outputs: list[EpisodeOutput], robots: list[str], motion: str) -> dict[str, list[str]]:
    """Per robot, each episode whose ``motion`` moves the end effector in a jump
    (``lerobot_xekbc.retarget.jumps``), in words; robots without jumps are left out."""
    found: dict[str, list[str]] = {}
    for robot in robots:
        for item in episode_results(outputs, robot):
            jumps = end_effector_jumps(item.result.method(motion).positions, item.result.fps)
            if jumps is not None:
                side = f", {item.arm} arm" if item.arm else ""
                found.setdefault(robot, []).append(
                    f"{item.demo}: episode {item.episode} (from frame {item.start}{side}): {jumps} of the episode"
                )
    return found


def check_executable(outputs: list[EpisodeOutput], robots: list[str], options: BuildOptions) -> None:
    """Refuse, before anything is written, a motion that breaks a robot's limits, speeds or collisions."""
    if options.allow_infeasible:
        return
    for robot in robots:
        for item in episode_results(outputs, robot):
            problems = infeasibilities(item.result, options.motion)
            if problems:
                where = f"robot '{robot}'" + (f" ({item.arm} arm)" if item.arm else "")
                raise XekbcError(
                    f"{item.demo}: episode {item.episode} (from frame {item.start}), "
                    f"{where}, motion '{options.motion}': "
                    f"{problems[0]}{f' (and {len(problems) - 1} more checks)' if len(problems) > 1 else ''}; "
                    "the robot cannot execute it (pass --allow-infeasible to write it anyway)"
                )


def write_datasets(
    outputs: list[EpisodeOutput],
    robots: list[str | Path | RobotCard],
    out: Path,
    options: BuildOptions = BuildOptions(),
) -> BuildReport:
    """Write one dataset per robot (card, card name or .toml path) from converted episodes into
    ``out/<repo_id>``: all staged first, then all moved into place, or none."""
    loaded = [r if isinstance(r, RobotCard) else load_card(r) for r in robots]
    names = _card_names(
        [
            (str(r.name if isinstance(r, RobotCard) else r), card.name)
            for r, card in zip(robots, loaded, strict=True)
        ]
    )
    cards = dict(zip(names, loaded, strict=True))
    _check_bimanual(options)
    paired = [o.demo for o in outputs if bool(o.arms) != options.bimanual]
    if paired:
        kind = "one arm" if options.bimanual else "a pair of arms"
        raise XekbcError(f"{paired[0]}: converted for {kind}; convert it with the same bimanual option")
    datasets = {options.dataset_name(name): card for name, card in cards.items()}
    _check_destinations(list(datasets), out, options)
    repo_ids, destinations = _destinations(list(datasets), out, options)
    check_executable(outputs, list(cards), options)
    options = options.at_rate(int(round(outputs[0].fps))) if outputs else options
    report = BuildReport(repo_ids=repo_ids, episodes=sum(len(o.segment_frames) for o in outputs))
    writer = _write_bimanual_dataset if options.bimanual else _write_dataset
    with OutputSet() as staged:
        for name, card in datasets.items():
            report.frames[name] = writer(
                card, repo_ids[name], outputs, staged.stage(destinations[name]), options
            )
        staged.commit()
    report.datasets = dict(destinations)
    return report
