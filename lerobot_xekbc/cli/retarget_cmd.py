"""``xekbc retarget``: a demonstration to robots by IK, JAM and imitation kinematics (Algorithm 1)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from lerobot_xekbc.cli.demo_options import add_demo_arguments, demo_options
from lerobot_xekbc.errors import XekbcError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "retarget",
        help="retarget a demonstration to robots",
        description="Scale the demonstrator's motion, map it through the joint matrix and solve imitation "
        "kinematics for each robot; write <robot>.npz, metrics.json, ee_trajectories.png, joint_angles.png "
        "and retargeting.rrd into --out.",
    )
    parser.add_argument("path", type=Path, help="demonstration file or OpenPose folder")
    parser.add_argument("--robot", action="append", dest="robots", required=True, metavar="NAME",
                        help="robot card name or .toml path (repeatable)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--imk", action="append", default=[], metavar="KEY=VALUE",
                        help="an imitation-kinematics parameter, e.g. eta_q=0.2 or max_outer=20 (repeatable)")
    parser.add_argument("--no-axis-signs", action="store_true",
                        help="copy human angles without following the joint axes' directions")
    parser.add_argument("--no-rrd", action="store_true", help="skip the Rerun recording")
    add_demo_arguments(parser)
    parser.set_defaults(run=run)


def imk_params(pairs: list[str]):  # noqa: ANN201
    """IMKParams with ``KEY=VALUE`` overrides, each converted to the field's type."""
    from lerobot_xekbc.kinematics.imk import IMKParams

    fields = {f.name: f for f in dataclasses.fields(IMKParams)}
    values = {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        if key not in fields or not text:
            raise XekbcError(f"--imk {pair!r}: expected KEY=VALUE with KEY one of {', '.join(fields)}")
        kind = type(getattr(IMKParams(), key))
        try:
            values[key] = (text.lower() in ("1", "true", "yes")) if kind is bool else kind(text)
        except ValueError:
            raise XekbcError(f"--imk {pair!r}: {text!r} is not a {kind.__name__}") from None
    return IMKParams(**values)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.demonstration import load_demonstration
    from lerobot_xekbc.kinematics import load_card
    from lerobot_xekbc.retarget.retarget import RetargetParams
    from lerobot_xekbc.retarget.run import metrics_table, retarget_all

    params = RetargetParams(imk=imk_params(args.imk), match_axis_signs=not args.no_axis_signs)
    for robot in args.robots:
        load_card(robot)  # unknown robots fail before any work
    demo = load_demonstration(args.path, demo_options(args))
    run_ = retarget_all(demo, args.robots, args.out, params, record=not args.no_rrd)
    print(metrics_table(run_.results))
    print(f"\nwrote {run_.metrics_path}, {', '.join(str(f) for f in run_.figures)}"
          + (f", {run_.recording}" if run_.recording else ""))  # fmt: skip
    return 0
