"""``xekbc place-robot``: a robot outside a cross-embodiment policy's set, ready for a fine-tune."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "place-robot",
        help="put a robot outside a cross-embodiment policy's set into its layout, for a fine-tune",
        description="Write the robot's own dataset in the policy's shared joint layout (OUT/dataset) and a copy of "
        "the policy whose statistics hold the robot's row (OUT/policy); fine-tune with lerobot-train "
        "--policy.path=OUT/policy --dataset.root=OUT/dataset/local/xekbc_placed_ROBOT, drive the robot with "
        "xekbc sim-eval --zero-shot.",
    )
    parser.add_argument(
        "--policy", type=Path, required=True, metavar="CKPT", help="a policy of a merged dataset"
    )
    parser.add_argument(
        "--dataset",
        type=Path,
        required=True,
        metavar="ROOT",
        help="the robot's own dataset (xekbc build-dataset)",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for dataset/ and policy/")
    parser.add_argument("--force", action="store_true", help="replace an earlier output")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.sim.fine_tune import place_for_fine_tune

    report = place_for_fine_tune(args.policy, args.dataset, args.out, force=args.force)
    held = f"; its joints {report.free} have no entry and are held still" if report.free else ""
    print(
        f"{report.robot}: {report.episodes} episodes, {report.frames} frames -> {report.dataset}{held}\n"
        f"policy with its statistics row -> {report.policy}\n"
        f"fine-tune: lerobot-train --policy.path={report.policy} --dataset.repo_id={report.repo_id} "
        f"--dataset.root={report.dataset} --steps=N --output_dir=DIR\n"
        f"drive it: xekbc sim-eval --policy CKPT --dataset {args.dataset} --zero-shot --out DIR"
    )
    return 0
