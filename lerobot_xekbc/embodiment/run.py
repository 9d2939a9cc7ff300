"""Train (or load) the human embodiment model, evaluate the human and every robot motion, write
``report.json``, ``report.md``, the energy figures and the recording."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from lerobot_xekbc.datasets import STATE, DatasetError, read_frames, read_info
from lerobot_xekbc.datasets.reader import PROVENANCE_FILE
from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.embodiment.calibration import HumanSplit
from lerobot_xekbc.embodiment.config import ABLATIONS, EmbodimentConfig
from lerobot_xekbc.embodiment.evaluate import HUMAN, GapEvaluation
from lerobot_xekbc.embodiment.features import human_features, robot_features
from lerobot_xekbc.embodiment.figures import FIGURE_FILES, plot_candidates, plot_energy
from lerobot_xekbc.embodiment.model import EmbodimentModel
from lerobot_xekbc.embodiment.report import report_dict, report_markdown
from lerobot_xekbc.embodiment.seeds import SeedSpread
from lerobot_xekbc.embodiment.train import train_embodiment_model
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.kinematics.lerobot_units import dataset_units
from lerobot_xekbc.outputs import atomic_output, write_text, write_with
from lerobot_xekbc.retarget.result import METHODS, RetargetResult

MODEL_DIR = "embodiment_model"


@dataclass(frozen=True)
class GapRun:
    """The evaluation and the files written for it."""

    evaluation: GapEvaluation
    report: dict
    model: EmbodimentModel
    model_path: Path
    files: list[Path]
    spread: SeedSpread | None = None  # every seed's evaluation (the first is ``evaluation``)


def save_model(model: EmbodimentModel, path: Path, info: dict) -> Path:
    """``save_pretrained`` into a staging folder, then moved into place (replacing an older model only then)."""
    with atomic_output(path) as staging:
        model.save_pretrained(staging)
        (staging / "training.json").write_text(json.dumps(info, indent=2))
    return path


def dataset_trajectories(root: Path) -> tuple[str, float, list[tuple[str, np.ndarray]]]:
    """The robot named by a LeRobotDataset, its fps, and each episode's observation.state as the
    chain's joint angles (rad): an SO-101 dataset's degrees and gripper converted at the one boundary."""
    info = read_info(root)
    robot = info.robot or info.robot_type
    if not robot:
        raise DatasetError(f"{root}: the dataset names no robot (meta/xekbc.json or its robot_type)")
    frames = read_frames(info, (STATE,))
    units = dataset_units(info.provenance, info.joint_names, str(Path(root) / PROVENANCE_FILE))
    q, index = units.to_chain(frames[STATE]), frames["episode_index"]
    return robot, info.fps, [(f"{root.name}/episode_{e}", q[index == e]) for e in np.unique(index)]


def run_gap(
    demos: list[Demonstration],
    results: dict[str, list[RetargetResult]],
    out: Path,
    config: EmbodimentConfig = EmbodimentConfig(),
    model: EmbodimentModel | None = None,
    datasets: list[Path] = (),
    record: bool = True,
    progress: bool = True,
    cards: dict[str, RobotCard] | None = None,
    split: HumanSplit = HumanSplit(),
    seeds_count: int = 1,
    extra_seed_epochs: int | None = None,
) -> GapRun:
    """Phases c-d on ``demos`` (each with its retargeting ``results``, keyed by demo path) and any
    LeRobotDatasets given; ``model`` skips training; ``cards`` (by robot name) for cards that are
    not bundled. The model trains on the demonstrator's frames outside ``split``'s held-out blocks;
    means and percentiles of the human and of every reconstruction of it use the held-out frames
    only (the curves show every frame). With ``seeds_count`` > 1 (and a model to train), as many
    models are trained with seeds ``config.seed``, ``config.seed + 1``, ... (the extra ones for
    ``extra_seed_epochs`` if given) and the report adds their spread and the ranking with ties."""
    cards = dict(cards or {})
    out.mkdir(parents=True, exist_ok=True)
    humans = [
        human_features(
            d.motion, config.max_units if model is None else model.config.max_units, d.sequence.fps, HUMAN
        )
        for d in demos
    ]
    if model is None:
        training = [part for human in humans for part in split.parts(human)[0]]
        model, log = train_embodiment_model(training, config, progress=progress)
        info = {
            "trained_on": [d.path for d in demos],
            "samples": log.samples,
            "seconds": log.seconds,
            "info_nce_first": log.losses[0],
            "info_nce_last": log.losses[-1],
            "held_out": asdict(split),
            "config": asdict(config),
        }
    else:
        info = {"loaded": True, "config": asdict(model.config)}
    evaluation = evaluate_motions(model, demos, humans, results, datasets, cards, split)
    evaluations, seeds = [evaluation], [model.config.seed]
    if "loaded" not in info and seeds_count > 1:
        extra = replace(config, epochs=extra_seed_epochs or config.epochs)
        for k in range(1, seeds_count):
            seeded = replace(extra, seed=config.seed + k)
            other, _ = train_embodiment_model(training, seeded, progress=progress)
            evaluations.append(evaluate_motions(other, demos, humans, results, datasets, cards, split))
            seeds.append(seeded.seed)
        info["ensemble"] = {"seeds": seeds, "extra_seed_epochs": extra.epochs}
    spread = SeedSpread(tuple(seeds), tuple(evaluations))
    model_path = save_model(model, out / MODEL_DIR, info)
    report = report_dict(evaluation, info | {"path": str(model_path)})
    markdown = report_markdown(evaluation)
    if spread.count > 1:
        report["seeds"] = spread.to_dict()
        markdown += "\n" + spread.markdown()
    files = [
        write_text(out / "report.json", json.dumps(report, indent=1)),
        write_text(out / "report.md", markdown),
    ]
    method = "imk" if all("imk" in evaluation.methods(r) for r in evaluation.robots()) else None
    if method:
        for ablation in ABLATIONS:
            files.append(
                write_with(
                    out / FIGURE_FILES[ablation],
                    lambda tmp, ablation=ablation: plot_energy(evaluation, method, ablation, tmp),
                )
            )
        files.append(write_with(out / "energy_candidates.png", lambda tmp: plot_candidates(evaluation, tmp)))
    if record and demos:
        from lerobot_xekbc.embodiment.recording import record_gap

        files.append(
            write_with(
                out / "embodiment_gap.rrd",
                lambda tmp: record_gap(demos[0], results.get(demos[0].path, []), evaluation, tmp, cards),
            )
        )
    return GapRun(evaluation, report, model, model_path, files, spread)


def evaluate_motions(
    model: EmbodimentModel,
    demos: list[Demonstration],
    humans: list,
    results: dict[str, list[RetargetResult]],
    datasets: list[Path],
    cards: dict[str, RobotCard],
    split: HumanSplit,
) -> GapEvaluation:
    """Score the human and every reconstruction (and dataset episode) with one model, calibrated on
    the held-out human frames."""
    max_units = model.config.max_units
    evaluation = GapEvaluation()
    for demo, human in zip(demos, humans, strict=True):
        held_out = split.scored(human.num_frames, human.fps)
        evaluation.add(model, human, HUMAN, HUMAN, demo.path, held_out)
        for result in results.get(demo.path, []):
            card = cards.get(result.robot) or load_card(result.robot)
            for method in METHODS:
                motion = robot_features(card, result.method(method).q, max_units, result.fps)
                counted = held_out if motion.num_frames == len(held_out) else None  # retimed: all
                evaluation.add(model, motion, result.robot, method, demo.path, counted)
    for root in datasets:
        robot, fps, episodes = dataset_trajectories(Path(root))
        card = cards.get(robot) or load_card(robot)
        for name, q in episodes:
            evaluation.add(
                model, robot_features(card, q, max_units, fps), card.name, f"dataset:{Path(root).name}", name
            )
    evaluation.calibrate()
    return evaluation
