"""``xekbc retarget``: a demonstration to robots by IK, JAM and imitation kinematics (Algorithm 1)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from lerobot_xekbc.cli.demo_options import add_arm_argument, add_demo_arguments, arms_of, check_arm_options
from lerobot_xekbc.cli.selection_options import add_selection_arguments
from lerobot_xekbc.cli.triangulate_cmd import add_calibration_argument, demonstration_from_args
from lerobot_xekbc.errors import ParameterError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "retarget",
        help="retarget a demonstration to robots",
        description="Scale the demonstrator's motion, map it through the joint matrix and solve imitation "
        "kinematics for each robot; write <robot>.npz, metrics.json, ee_trajectories.png, joint_angles.png "
        "and retargeting.rrd into --out.",
    )
    parser.add_argument(
        "path",
        type=Path,
        nargs="+",
        help="demonstration file or OpenPose folder; with --calibration, the OpenPose 2D folders of the cameras",
    )
    parser.add_argument(
        "--robot",
        action="append",
        dest="robots",
        required=True,
        metavar="NAME",
        help="robot card name or .toml path (repeatable)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_imk_arguments(parser)
    parser.add_argument(
        "--no-axis-signs",
        action="store_true",
        help="copy human angles without following the joint axes' directions",
    )
    parser.add_argument("--no-rrd", action="store_true", help="skip the Rerun recording")
    add_arm_argument(parser)
    add_demo_arguments(parser)
    add_calibration_argument(parser)
    add_selection_arguments(parser)
    parser.set_defaults(run=run)


_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


def _option_value(pair: str, key: str, text: str, annotation: str) -> object:
    """``text`` as a value of the field type ``annotation`` (float, int, bool or str)."""
    try:
        if annotation == "bool":
            if text.lower() not in _TRUE + _FALSE:
                raise ValueError
            return text.lower() in _TRUE
        if annotation in ("float", "int"):
            return float(text) if annotation == "float" else int(text)
        if annotation == "str":
            return text
    except ValueError:
        need = {"bool": "true or false", "int": "an integer", "float": "a number"}[annotation]
        raise ParameterError(
            f"--imk {pair}: {key} must be {need}, not {text!r}", key, f"must be {need}"
        ) from None
    raise ParameterError(
        f"--imk {pair}: {key} cannot be set from the command line", key, "cannot be set here"
    )


def add_imk_arguments(parser: argparse.ArgumentParser, defaults_note: str = "") -> None:
    """``--imk-solver`` and the repeatable ``--imk KEY=VALUE`` of the chosen solver; ``defaults_note``
    names a command's own defaults in the help."""
    parser.add_argument(
        "--imk-solver",
        choices=["trajectory", "paper"],
        default="trajectory",
        help="trajectory: the whole episode at once, inside the robot's limits (default); "
        "paper: Algorithm 1 frame by frame, as the paper",
    )
    parser.add_argument(
        "--imk",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a parameter of the chosen IMK solver, e.g. joint_weight=0.02 (trajectory) or "
        f"eta_q=0.2 (paper) (repeatable){defaults_note}",
    )
    parser.add_argument(
        "--retime",
        action="store_true",
        help="where the demonstrator moves faster than the robot may, play the episode slower "
        "(by the reported factor) instead of following within the speed limits (the default)",
    )


def retarget_params(args: argparse.Namespace, trajectory_defaults: dict | None = None):  # noqa: ANN201
    """RetargetParams from ``--imk-solver``, ``--imk``, ``--retime`` and ``--no-axis-signs``;
    ``trajectory_defaults`` are a command's own trajectory-solver values, which ``--imk`` overrides."""
    from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams
    from lerobot_xekbc.retarget.retarget import RetargetParams

    solver = getattr(args, "imk_solver", "trajectory")
    signs = not getattr(args, "no_axis_signs", False)
    retime = bool(getattr(args, "retime", False))
    if solver == "paper":
        return RetargetParams(imk=imk_params(args.imk), solver=solver, match_axis_signs=signs, retime=retime)
    return RetargetParams(
        trajectory=imk_params(args.imk, TrajectoryIMKParams, trajectory_defaults),
        solver=solver,
        match_axis_signs=signs,
        retime=retime,
    )


def imk_params(pairs: list[str], kind: type | None = None, defaults: dict | None = None):  # noqa: ANN201
    """IMKParams (or ``kind``), ``defaults`` over its own, with ``KEY=VALUE`` overrides: unknown
    keys, unparsable and out-of-range values refused by name."""
    from lerobot_xekbc.kinematics.imk import IMKParams
    from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams
    from lerobot_xekbc.validation import unknown_key_reason

    kind = IMKParams if kind is None else kind
    fields = {
        f.name: (f.type if isinstance(f.type, str) else f.type.__name__) for f in dataclasses.fields(kind)
    }
    values: dict[str, object] = dict(defaults or {})
    texts: dict[str, str] = {}
    for pair in pairs:
        key, sep, text = (part.strip() for part in pair.partition("="))
        if not sep or not key or not text:
            raise ParameterError(
                f"--imk {pair}: expected KEY=VALUE, e.g. eta_q=0.2", "--imk", "expected KEY=VALUE"
            )
        if key not in fields:
            other = "paper" if kind is not IMKParams else "trajectory"
            other_kind = IMKParams if other == "paper" else TrajectoryIMKParams
            if key in {f.name for f in dataclasses.fields(other_kind)}:
                raise ParameterError(
                    f"--imk {pair}: '{key}' is a parameter of --imk-solver {other}", key, "other solver"
                )
            raise ParameterError(f"--imk {pair}: {unknown_key_reason(key, fields)}", key, "unknown key")
        values[key] = _option_value(pair, key, text, fields[key])
        texts[key] = text
    try:
        return kind(**values)
    except ParameterError as err:
        given = f" {err.field}={texts[err.field]}" if err.field in texts else ""
        raise ParameterError(f"--imk{given}: {err.reason}", err.field, err.reason) from None


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.kinematics import load_card
    from lerobot_xekbc.outputs import output_folder
    from lerobot_xekbc.retarget.run import metrics_table, retarget_all

    check_arm_options(args)
    output_folder(args.out)
    params = retarget_params(args)
    for robot in args.robots:
        load_card(robot)  # unknown robots fail before any work
    demo = demonstration_from_args(args.path, args, "retarget")
    if args.arm == "both":
        from lerobot_xekbc.demonstration import arm_demonstrations
        from lerobot_xekbc.retarget.run import retarget_arms

        runs = retarget_arms(
            arm_demonstrations(demo, arms_of(args)), args.robots, args.out, params, record=not args.no_rrd
        )
        for arm, arm_run in runs.items():
            print(f"{arm} arm:\n{metrics_table(arm_run.results)}\n")
        written = [str(path) for arm_run in runs.values() for path in arm_run.paths]
        print(f"wrote {', '.join(written)}")
        return 0
    run_ = retarget_all(demo, args.robots, args.out, params, record=not args.no_rrd)
    print(metrics_table(run_.results))
    print(
        f"\nwrote {run_.metrics_path}, {', '.join(str(f) for f in run_.figures)}"
        + (f", {run_.recording}" if run_.recording else "")
    )
    if args.select_by_energy:
        from lerobot_xekbc.cli.selection_options import select_by_energy

        cards = [load_card(robot) for robot in args.robots]
        base = {r.robot: [r] for r in run_.results}
        select_by_energy(args, [demo], cards, params, args.out, base)
    return 0
