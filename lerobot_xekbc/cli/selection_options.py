"""``--select-by-energy`` for ``retarget`` and ``build-dataset``: phase d over the retargeting balance."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.validation import AT_LEAST_1, check_option

SELECTION_EPOCHS = 60  # the main job's schedule for the human embodiment model
SELECTION_FILES = ("energy_selection.json", "energy_selection.md", "energy_balance.png")


def _weights(text: str) -> tuple[float, ...]:
    try:
        weights = tuple(float(w) for w in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of numbers") from None
    if not weights or any(not w > 0 for w in weights):
        raise argparse.ArgumentTypeError(f"'{text}': every joint weight must be positive")
    return weights


def add_selection_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of the energy-guided choice of the retargeting balance."""
    group = parser.add_argument_group("energy-guided selection (phase d)")
    group.add_argument(
        "--select-by-energy",
        action="store_true",
        help="sweep the balance per robot (IK, JAM, the default IMK and the trajectory IMK at each "
        "--joint-weights), score each motion with the human embodiment model's human percentile and keep "
        "the most human-like; writes energy_selection.json/.md and energy_balance.png",
    )
    group.add_argument(
        "--joint-weights",
        type=_weights,
        metavar="W,W,...",
        help="the trajectory IMK joint weights swept (default: 7 log-spaced from 0.001 to 0.1)",
    )
    group.add_argument(
        "--selection-model",
        metavar="DIR",
        help="a saved embodiment model (folder or Hub repo id, e.g. xekbc gap's DIR/embodiment_model) "
        "instead of training one on the demonstrations",
    )
    group.add_argument(
        "--selection-epochs",
        type=int,
        default=SELECTION_EPOCHS,
        help=f"epochs of the embodiment model trained for the selection (default {SELECTION_EPOCHS})",
    )
    group.add_argument(
        "--selection-seeds",
        type=int,
        default=1,
        metavar="N",
        help="train N models (seeds 0..N-1) and score with their mean (default 1)",
    )


def energy_scorer(args: argparse.Namespace, demos: list):  # noqa: ANN201
    """The scorer of the selection: a loaded model, or models trained on ``demos``, calibrated on
    their held-out frames."""
    from dataclasses import replace

    from lerobot_xekbc.embodiment.config import EmbodimentConfig
    from lerobot_xekbc.embodiment.model import EmbodimentModel
    from lerobot_xekbc.embodiment.selection import EnergyScorer, train_human_models

    check_option("--selection-epochs", args.selection_epochs, AT_LEAST_1, integer=True)
    check_option("--selection-seeds", args.selection_seeds, AT_LEAST_1, integer=True)
    if args.selection_model:
        try:
            models = [EmbodimentModel.from_pretrained(str(args.selection_model))]
        except Exception as error:  # noqa: BLE001
            raise XekbcError(f"{args.selection_model}: cannot load an embodiment model ({error})") from None
    else:
        config = replace(EmbodimentConfig(), epochs=args.selection_epochs)
        models = train_human_models(demos, config, args.selection_seeds, progress=True)
    return EnergyScorer.calibrated(models, demos)


def select_by_energy(args: argparse.Namespace, demos: list, cards: list, params, out: Path, base=None):  # noqa: ANN001, ANN201
    """Sweep every robot's balance on ``demos``, print the curve and the choice, write the files
    into ``out``; the sweeps by robot name."""
    from lerobot_xekbc.embodiment.figures import plot_balance
    from lerobot_xekbc.embodiment.selection import DEFAULT_JOINT_WEIGHTS, sweep_balance, sweep_table
    from lerobot_xekbc.outputs import write_text, write_with

    scorer = energy_scorer(args, demos)
    sweeps = [
        sweep_balance(
            demos,
            card,
            scorer,
            params,
            args.joint_weights or DEFAULT_JOINT_WEIGHTS,
            base=None if base is None else base[card.name],
        )
        for card in cards
    ]
    table = sweep_table(sweeps)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / SELECTION_FILES[0], json.dumps({s.robot: s.to_dict() for s in sweeps}, indent=2))
    write_text(out / SELECTION_FILES[1], table)
    write_with(out / SELECTION_FILES[2], lambda tmp: plot_balance(sweeps, tmp))
    print("\nEnergy-guided selection (phase d over the balance; lowest human percentile, then energy):")
    print(table)
    for s in sweeps:
        c = s.choice
        weight = "" if c.joint_weight is None or c.method != "imk" else f" (joint weight {c.joint_weight:g})"
        print(f"{s.robot}: chose {c.label}{weight}, human percentile {c.score.percentile:.0f}")
    print("wrote " + ", ".join(str(out / f) for f in SELECTION_FILES))
    return {s.robot: s for s in sweeps}


def build_selected(paths: list, args: argparse.Namespace, options):  # noqa: ANN001, ANN201
    """build-dataset --select-by-energy: per robot, the chosen candidate's retargeting and motion
    become the dataset's (every demonstration of a robot with the same choice)."""
    from dataclasses import replace

    from dataset_builders.build import BuildReport, build_datasets
    from dataset_builders.inputs import expand_inputs
    from lerobot_xekbc.demonstration import load_demonstration
    from lerobot_xekbc.kinematics import load_card

    if args.calibration is not None:
        raise XekbcError(
            "--select-by-energy is not taken with --calibration; triangulate first (xekbc triangulate "
            "CAMDIR ... --calibration FILE --out DIR) and build the datasets from DIR"
        )
    cards = [load_card(robot) for robot in args.robots]  # unknown robots fail before any work
    demos = [load_demonstration(path, options.demo_options) for path in expand_inputs(paths)]
    sweeps = select_by_energy(args, demos, cards, options.params, Path(args.out))
    merged = BuildReport()
    for robot, card in zip(args.robots, cards, strict=True):
        choice = sweeps[card.name].choice
        report = build_datasets(
            paths, [robot], args.out, replace(options, params=choice.params, motion=choice.method)
        )
        merged.datasets |= report.datasets
        merged.repo_ids |= report.repo_ids
        merged.frames |= report.frames
        merged.skipped |= report.skipped
        merged.episodes = report.episodes
    return merged
