"""``xekbc train-config``: a ``lerobot-train --config_path`` file for a dataset, its schedule in epochs."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    from lerobot_xekbc.policy.schedule import TEMPLATE_EPOCHS, TEMPLATES

    paper = ", ".join(f"{robot} {epochs}" for robot, epochs in TEMPLATE_EPOCHS.items())
    parser = subparsers.add_parser(
        "train-config",
        help="write a lerobot-train config for a dataset, the schedule in epochs",
        description="Write the xekbc_ibc options of configs/train/ for a dataset, with the number of steps that "
        f"makes the template's epochs over the dataset's frames ({paper}: the paper's, but 500 for AMIR where "
        "the paper has 340; the SO-101's the demo's, its options the demo's with three times the state "
        "noise), and no fewer than the template's own steps for a short dataset, for `lerobot-train --config_path FILE`. For a "
        "dataset built with a velocity over several frames (build-dataset's defaults) the policy takes that "
        "span, and with the demo and so101 templates the time since the episode's start as well.",
    )
    parser.add_argument("dataset", type=Path, metavar="ROOT", help="the LeRobotDataset to train on")
    parser.add_argument("--out", type=Path, required=True, help="the config file (.json) to write")
    parser.add_argument(
        "--template",
        choices=TEMPLATES,
        help="the options to start from (default: the dataset's robot's own when it has one, the paper's "
        "four and the SO-101, else demo)",
    )
    parser.add_argument(
        "--epochs",
        type=int,
        help="passes over the dataset, as many steps as they make (default: the template's, and at least "
        "its steps)",
    )
    parser.add_argument("--batch-size", type=int, help="frames per step (default: the template's)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.outputs import write_json
    from lerobot_xekbc.policy.schedule import template_for, training_config
    from lerobot_xekbc.validation import AT_LEAST_1, check_option

    check_option("--epochs", args.epochs, AT_LEAST_1, integer=True)
    check_option("--batch-size", args.batch_size, AT_LEAST_1, integer=True)
    info = read_info(args.dataset)
    robot = str((info.provenance.get("robot") or {}).get("name", ""))
    name = args.template or template_for(robot)
    config, schedule = training_config(
        name,
        info.repo_id,
        info.root.resolve(),
        info.meta.total_frames,
        args.epochs,
        args.batch_size,
        info.velocity_frames,
    )
    write_json(args.out, config)
    frames = config["policy"].get("velocity_frames", 1)
    spans = f", velocity over {frames} frames" if frames > 1 else ""
    if config["policy"].get("clock_input"):
        spans += ", the time since the episode's start as an input (the clock)"
    if config["policy"].get("ema_decay"):
        spans += f", inference on the average of the weights (ema_decay {config['policy']['ema_decay']})"
    print(f"{args.out}: template {name}, {schedule.describe()}{spans}")
    print(f"train with: lerobot-train --config_path {args.out} --output_dir DIR")
    return 0
