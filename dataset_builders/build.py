"""Build one LeRobotDataset per robot from many demonstrations, atomically.

All demos are converted first (in parallel processes when asked); only then is each dataset
written, into a temporary folder beside its destination that is renamed into place when complete.
An error or an interruption leaves no dataset folder behind, and an existing dataset is kept
unless ``force``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lerobot_xekbc import __version__
from lerobot_xekbc.demonstration import DemonstrationOptions
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.retarget.result import METHODS
from lerobot_xekbc.retarget.retarget import RetargetParams

from dataset_builders.card import dataset_description, write_card
from dataset_builders.episodes import EpisodeJob, EpisodeOutput, convert
from dataset_builders.inputs import expand_inputs
from dataset_builders.schema import dataset_features, episode_columns

DEFAULT_REPO_ID = "local/xekbc_{robot}"
DEFAULT_TASK = "imitate the demonstrated right-arm motion"
META_FILE = "meta/xekbc.json"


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
    """The repo id of one robot's dataset; it must look like 'owner/name'."""
    repo_id = pattern.format(robot=robot)
    owner, _, name = repo_id.partition("/")
    if not owner or not name or "/" in name:
        raise XekbcError(f"repo id '{repo_id}' (from '{pattern}') must look like 'owner/name'")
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


def _write_dataset(card: RobotCard, repo_id: str, outputs: list[EpisodeOutput], root: Path, options: BuildOptions) -> int:
    """Write one robot's dataset into ``root`` (which must not exist); returns its frame count."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    robot = card.name
    first = outputs[0].results[robot][0]
    features = dataset_features(first, card.K, options.environment_state)
    fps = int(round(outputs[0].fps))
    dataset = LeRobotDataset.create(repo_id, fps, features, root=root, robot_type=card.name, use_videos=False)
    frames = 0
    try:
        for output in outputs:
            for result in output.results[robot]:
                columns = episode_columns(result, card.K, options.motion, options.environment_state)
                for t in range(len(columns["action"])):
                    dataset.add_frame({key: value[t] for key, value in columns.items()} | {"task": options.task})
                dataset.save_episode()
                frames += len(columns["action"])
    finally:
        # Close LeRobot's writers now: left to garbage collection, they would write metadata into
        # the staging folder after it has been removed.
        dataset.finalize()
    meta = {
        "lerobot_xekbc_version": __version__,
        "robot": {"name": card.name, "title": card.title, "urdf": card.urdf.name, "base_link": card.base_link,
                  "tip_link": card.tip_link, "source": card.source},
        "joint_names": list(first.joint_names),
        "joint_limits": {"lower": first.lower.tolist(), "upper": first.upper.tolist(),
                         "velocity": card.model.velocity_limit.tolist()},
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
            {method: result.metrics()[method] for method in METHODS} for o in outputs for result in o.results[robot]
        ],
    }  # fmt: skip
    (root / META_FILE).write_text(json.dumps(meta, indent=2))
    write_card(root, dataset_description(meta, frames, fps))
    return frames


def build_datasets(inputs: list[str | Path], robots: list[str], out: Path, options: BuildOptions = BuildOptions()) -> BuildReport:
    """Convert every demo in ``inputs`` for every robot into ``out/<repo_id>``."""
    if options.motion not in METHODS:
        raise XekbcError(f"motion must be one of {', '.join(METHODS)}, not '{options.motion}'")
    specs = {load_card(robot).name: str(robot) for robot in robots}  # unknown robots fail before any work
    _check_destinations(list(specs), out, options)
    demos = expand_inputs(inputs)
    jobs = [EpisodeJob(str(d), tuple(specs.values()), options.fps, options.segments, options.demo_options, options.params)
            for d in demos]  # fmt: skip
    outputs, skipped = _convert_all(jobs, options)
    if not outputs:
        raise XekbcError(f"no demonstration could be converted: {'; '.join(f'{d}: {r}' for d, r in skipped.items())}")
    report = write_datasets(outputs, list(specs.values()), out, options)
    report.skipped = skipped
    return report


def _destinations(names: list[str], out: Path, options: BuildOptions) -> tuple[dict[str, str], dict[str, Path]]:
    repo_ids = {name: repo_id_for(options.repo_id, name) for name in names}
    return repo_ids, {name: Path(out) / repo_ids[name] for name in names}


def _check_destinations(names: list[str], out: Path, options: BuildOptions) -> None:
    existing = [str(path) for path in _destinations(names, out, options)[1].values() if path.exists()]
    if existing and not options.force:
        raise DatasetExistsError(f"{', '.join(existing)} already exist; pass force (--force) to replace them")


def write_datasets(
    outputs: list[EpisodeOutput], robots: list[str | Path | RobotCard], out: Path, options: BuildOptions = BuildOptions()
) -> BuildReport:
    """Write one dataset per robot (card, card name or .toml path) from converted episodes, each
    atomically into ``out/<repo_id>``."""
    cards = {card.name: card for card in (r if isinstance(r, RobotCard) else load_card(r) for r in robots)}
    _check_destinations(list(cards), out, options)
    repo_ids, destinations = _destinations(list(cards), out, options)
    report = BuildReport(repo_ids=repo_ids, episodes=sum(len(o.segment_frames) for o in outputs))
    for name, card in cards.items():
        destination = destinations[name]
        destination.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{destination.name}.partial-", dir=destination.parent))
        try:
            report.frames[name] = _write_dataset(card, repo_ids[name], outputs, staging / "dataset", options)
            if destination.exists():
                shutil.rmtree(destination)
            (staging / "dataset").rename(destination)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        report.datasets[name] = destination
    return report
