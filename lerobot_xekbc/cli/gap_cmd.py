"""``xekbc gap``: the human embodiment model and the embodiment gap of every robot (phases c-d)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_xekbc.cli.demo_options import add_demo_arguments, demo_options, resolve_hub_paths
from lerobot_xekbc.cli.retarget_cmd import add_imk_arguments, retarget_params
from lerobot_xekbc.cli.triangulate_cmd import add_calibration_argument, camera_folders_demonstration
from lerobot_xekbc.errors import ParameterError, XekbcError
from lerobot_xekbc.validation import AT_LEAST_1, check_option


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from lerobot_xekbc.embodiment.config import EmbodimentConfig

    default = EmbodimentConfig()
    parser = subparsers.add_parser(
        "gap",
        help="measure the embodiment gap between the demonstrator and robots",
        description="Train the human embodiment model on the demonstrations (or load one), retarget them to "
        "each robot and score the IK, JAM and IMK motions (and any --dataset) with it; write report.md, "
        "report.json, energy_*.png, embodiment_gap.rrd and the model into --out.",
    )
    parser.add_argument(
        "paths",
        type=Path,
        nargs="+",
        metavar="PATH",
        help="demonstration files or OpenPose folders; with --calibration, the OpenPose 2D folders of the "
        "cameras of one capture",
    )
    parser.add_argument(
        "--robot",
        action="append",
        dest="robots",
        default=[],
        metavar="NAME",
        help="robot card name or .toml path (repeatable)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--dataset",
        action="append",
        type=Path,
        default=[],
        metavar="ROOT",
        help="also score the observation.state episodes of this LeRobotDataset (repeatable)",
    )
    parser.add_argument(
        "--embodiment-model",
        type=Path,
        metavar="DIR",
        help="a saved embodiment model (folder or Hub repo id) instead of training one",
    )
    parser.add_argument(
        "--epochs", type=int, default=default.epochs, help=f"training epochs (default {default.epochs})"
    )
    parser.add_argument(
        "--hidden-dim", type=int, default=default.hidden_dim, help=f"(default {default.hidden_dim})"
    )
    parser.add_argument(
        "--layers", type=int, default=default.num_layers, help=f"hidden layers (default {default.num_layers})"
    )
    parser.add_argument(
        "--max-units",
        type=int,
        default=default.max_units,
        help=f"joint units of the input layout (default {default.max_units})",
    )
    parser.add_argument("--seed", type=int, default=default.seed, help=f"(default {default.seed})")
    parser.add_argument(
        "--seeds",
        type=int,
        default=1,
        metavar="N",
        help="train N models with seeds SEED, SEED+1, ...; the report adds each score's mean and spread "
        "(std) over them and the ranking with ties (default 1)",
    )
    parser.add_argument(
        "--extra-seed-epochs",
        type=int,
        metavar="N",
        help="with --seeds: train the models after the first for N epochs (default: --epochs)",
    )
    parser.add_argument(
        "--push-to-hub", metavar="REPO_ID", help="also push the embodiment model to this Hub repository"
    )
    parser.add_argument("--no-rrd", action="store_true", help="skip the Rerun recording")
    add_demo_arguments(parser)
    add_imk_arguments(parser)  # retarget as the datasets were built, so the IMK rows score those motions
    add_calibration_argument(parser)
    parser.set_defaults(run=run)


# EmbodimentConfig fields set from the command line, and their options.
_CONFIG_OPTIONS = {
    "epochs": "--epochs",
    "hidden_dim": "--hidden-dim",
    "num_layers": "--layers",
    "max_units": "--max-units",
    "seed": "--seed",
}


def training_config(args: argparse.Namespace):  # noqa: ANN201
    """The embodiment model's settings from the options; a value out of range is refused by option name."""
    from dataclasses import replace

    from lerobot_xekbc.embodiment.config import EmbodimentConfig

    values = {field: getattr(args, option[2:].replace("-", "_")) for field, option in _CONFIG_OPTIONS.items()}
    try:
        return replace(EmbodimentConfig(), **values)
    except ParameterError as err:
        option = _CONFIG_OPTIONS.get(err.field, err.field)
        raise ParameterError(f"{option} {values.get(err.field)}: {err.reason}", option, err.reason) from None


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.demonstration import load_demonstration
    from lerobot_xekbc.embodiment.model import EmbodimentModel
    from lerobot_xekbc.embodiment.run import run_gap
    from lerobot_xekbc.kinematics import load_card
    from lerobot_xekbc.outputs import output_folder
    from lerobot_xekbc.retarget.retarget import retarget

    output_folder(args.out)
    if not args.robots and not args.dataset:
        raise XekbcError("give at least one --robot or --dataset to compare with the demonstrator")
    config = training_config(args)
    check_option("--seeds", args.seeds, AT_LEAST_1, integer=True)
    check_option("--extra-seed-epochs", args.extra_seed_epochs, AT_LEAST_1, integer=True)
    if args.seeds > 1 and args.embodiment_model is not None:
        raise XekbcError("--seeds trains models; it cannot be combined with --embodiment-model")
    cards = {
        card.name: card for card in (load_card(robot) for robot in args.robots)
    }  # unknown robots fail first
    model = None
    if args.embodiment_model is not None:
        try:
            model = EmbodimentModel.from_pretrained(str(args.embodiment_model))
        except Exception as error:  # noqa: BLE001
            raise XekbcError(f"{args.embodiment_model}: cannot load an embodiment model ({error})") from None
    args.paths = resolve_hub_paths(args.paths, args)
    if args.calibration is not None:
        demos = [camera_folders_demonstration(args.paths, args)]
    else:
        demos = [load_demonstration(path, demo_options(args)) for path in args.paths]
    params = retarget_params(args)
    results = {demo.path: [retarget(demo, card, params) for card in cards.values()] for demo in demos}
    gap = run_gap(
        demos,
        results,
        args.out,
        config,
        model,
        args.dataset,
        record=not args.no_rrd,
        cards=cards,
        seeds_count=args.seeds,
        extra_seed_epochs=args.extra_seed_epochs,
    )
    print((args.out / "report.md").read_text())
    print("wrote " + ", ".join(str(f) for f in gap.files) + f", {gap.model_path}")
    if args.push_to_hub:
        url = gap.model.push_to_hub(args.push_to_hub)
        print(f"pushed the embodiment model to {url}")
    return 0
