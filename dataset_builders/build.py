"""Build one LeRobotDataset per robot from many demonstrations, all or nothing.

Repo ids are checked (exactly 'owner/name', inside ``out``, one per robot) before any work. All demos
are converted first (in parallel processes when asked); then every robot's dataset is written into a
hidden staging folder beside its destination, and only when all are complete are they moved into place
(``lerobot_xekbc.outputs``). An error or an interruption leaves no dataset behind, and an existing
dataset is kept unless ``force``, in which case it is replaced only by a complete new one.
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from dataset_builders.card import dataset_description, write_card
from dataset_builders.episodes import EpisodeJob, EpisodeOutput, convert
from dataset_builders.inputs import expand_inputs
from dataset_builders.schema import dataset_features, episode_columns
from lerobot_xekbc import __version__
from lerobot_xekbc.datasets import PROVENANCE_FILE
from lerobot_xekbc.demonstration import DemonstrationOptions
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.outputs import OutputSet, clean_stale, first_collision, repo_id_parts, safe_child
from lerobot_xekbc.retarget.executability import infeasibilities
from lerobot_xekbc.retarget.result import METHODS
from lerobot_xekbc.retarget.retarget import RetargetParams
from lerobot_xekbc.video_backend import video_backend

DEFAULT_REPO_ID = "local/xekbc_{robot}"
DEFAULT_TASK = "imitate the demonstrated right-arm motion"


class DatasetExistsError(XekbcError, FileExistsError):
    """The destination of a dataset already exists and ``force`` was not given."""


@dataclass(frozen=True)
class BuildOptions:
    """How demonstrations become datasets."""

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


@dataclass
class BuildReport:
    """What was written and what was skipped."""

    datasets: dict[str, Path] = field(default_factory=dict)  # robot -> dataset root
    repo_ids: dict[str, str] = field(default_factory=dict)
    episodes: int = 0
    frames: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)  # demo -> reason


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
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    robot = card.name
    first = outputs[0].results[robot][0]
    features = dataset_features(first, card.K, options.environment_state, card.lerobot)
    fps = int(round(outputs[0].fps))
    dataset = LeRobotDataset.create(
        repo_id,
        fps,
        features,
        root=root,
        robot_type=card.name if card.lerobot is None else card.lerobot.robot_name,
        use_videos=False,
        video_backend=video_backend(features),
    )
    frames = 0
    try:
        for output in outputs:
            for segment, result in enumerate(output.results[robot]):
                columns = episode_columns(
                    result,
                    card.K,
                    options.motion,
                    options.environment_state,
                    card.lerobot,
                    card.lerobot_order,
                    output.opening(segment),
                )
                for t in range(len(columns["action"])):
                    dataset.add_frame(
                        {key: value[t] for key, value in columns.items()} | {"task": options.task}
                    )
                dataset.save_episode()
                frames += len(columns["action"])
    finally:
        # Close LeRobot's writers now: left to garbage collection, they would write metadata into
        # the staging folder after it has been removed.
        dataset.finalize()
    meta = {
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
        "task": options.task,
        "retargeting_params": options.params.to_dict(),
        "demonstration_options": asdict(options.demo_options),
        "episodes": [o.provenance for o in outputs],
        "metrics": [
            {method: result.metrics()[method] for method in METHODS}
            for o in outputs
            for result in o.results[robot]
        ],
        "executability": {
            "motion": options.motion,
            "allowed_infeasible": options.allow_infeasible,
            "episodes": executability(outputs, robot, options.motion),
        },
    }
    (root / PROVENANCE_FILE).write_text(json.dumps(meta, indent=2))
    write_card(root, dataset_description(meta, frames, fps), robot)
    return frames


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
    specs = _card_names(
        [(str(robot), load_card(robot).name) for robot in robots]
    )  # bad robots fail before any work
    _check_destinations(list(specs), out, options)
    demos = expand_inputs(inputs)
    jobs = [
        EpisodeJob(
            str(d), tuple(specs.values()), options.fps, options.segments, options.demo_options, options.params
        )
        for d in demos
    ]
    outputs, skipped = _convert_all(jobs, options)
    if not outputs:
        raise XekbcError(
            f"no demonstration could be converted: {'; '.join(f'{d}: {r}' for d, r in skipped.items())}"
        )
    report = write_datasets(outputs, list(specs.values()), out, options)
    report.skipped = skipped
    return report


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


def check_executable(outputs: list[EpisodeOutput], robots: list[str], options: BuildOptions) -> None:
    """Refuse, before anything is written, a motion that breaks a robot's limits, speeds or collisions."""
    if options.allow_infeasible:
        return
    for robot in robots:
        episode = 0
        for output in outputs:
            for (start, _), result in zip(output.segment_frames, output.results[robot], strict=True):
                problems = infeasibilities(result, options.motion)
                if problems:
                    raise XekbcError(
                        f"{output.demo}: episode {episode} (from frame {start}), robot '{robot}', motion '{options.motion}': "
                        f"{problems[0]}{f' (and {len(problems) - 1} more checks)' if len(problems) > 1 else ''}; "
                        "the robot cannot execute it (pass --allow-infeasible to write it anyway)"
                    )
                episode += 1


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
    _check_destinations(list(cards), out, options)
    repo_ids, destinations = _destinations(list(cards), out, options)
    check_executable(outputs, list(cards), options)
    report = BuildReport(repo_ids=repo_ids, episodes=sum(len(o.segment_frames) for o in outputs))
    with OutputSet() as staged:
        for name, card in cards.items():
            report.frames[name] = _write_dataset(
                card, repo_ids[name], outputs, staged.stage(destinations[name]), options
            )
        staged.commit()
    report.datasets = dict(destinations)
    return report
