"""``xekbc build-dataset``: demonstrations to one LeRobotDataset (v3.0) per robot."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from lerobot_xekbc.cli.demo_options import (
    add_arm_argument,
    add_demo_arguments,
    check_arm_options,
    demo_options,
    resolve_hub_paths,
)
from lerobot_xekbc.cli.retarget_cmd import add_imk_arguments
from lerobot_xekbc.cli.selection_options import add_selection_arguments
from lerobot_xekbc.cli.triangulate_cmd import add_calibration_argument, camera_folders_demonstration
from lerobot_xekbc.demonstration import AUTO_SMOOTHING, DEFAULT_SMOOTHING
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.validation import AT_LEAST_1, check_option

# A policy's dataset is built as noisy captures of one's own need it (docs/policy.md, "Captures like
# real ones"): the cut-off chosen from the capture, the velocity over 0.4 s. The energy-guided selection
# scores with the embodiment model, whose scale holds at DEFAULT_SMOOTHING, so it reads at that.
DATASET_SMOOTHING = AUTO_SMOOTHING
SELECTION_SMOOTHING = DEFAULT_SMOOTHING
DATASET_VELOCITY_FRAMES = "auto"  # dataset_builders.schema.AUTO_VELOCITY_FRAMES
# The trajectory IMK keeps a dataset's joint steps within this fraction of the speed limits (the
# solver's own default 0.97), so that a policy behind its reference has speed left to catch up with
# (docs/datasets.md, "Speed headroom"); ``--imk velocity_fraction=X`` overrides it.
DATASET_VELOCITY_FRACTION = 0.85
# build-dataset's own trajectory-solver values, under any --imk KEY=VALUE.
DATASET_TRAJECTORY_DEFAULTS = {"velocity_fraction": DATASET_VELOCITY_FRACTION}


def dataset_retarget_params():  # noqa: ANN201
    """The retargeting ``build-dataset`` runs without ``--imk`` options (for code that builds as it does)."""
    from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams
    from lerobot_xekbc.retarget.retarget import RetargetParams

    return RetargetParams(trajectory=TrajectoryIMKParams(**DATASET_TRAJECTORY_DEFAULTS))


def _segment(text: str) -> tuple[float, float]:
    start, sep, stop = text.partition(":")
    try:
        span = (float(start), float(stop))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not START:STOP in seconds") from None
    if not sep or not all(math.isfinite(t) for t in span) or span[1] <= span[0]:
        raise argparse.ArgumentTypeError(f"'{text}' is not START:STOP with STOP > START")
    return span


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "build-dataset",
        help="build a LeRobotDataset per robot",
        description="Retarget demonstrations (files, folders or globs of any supported format) to robots and "
        "write one LeRobotDataset per robot under --out/<repo id>, ready for lerobot-train, "
        "lerobot-dataset-viz and the Hub.",
    )
    parser.add_argument(
        "paths",
        nargs="+",
        help="demonstration files, folders, globs or hub:USER/NAME; with --calibration, the OpenPose 2D folders "
        "of the cameras of one capture",
    )
    parser.add_argument(
        "--robot",
        action="append",
        dest="robots",
        required=True,
        metavar="NAME",
        help="robot card name or .toml path (repeatable)",
    )
    parser.add_argument("--out", type=Path, required=True, help="root folder of the datasets")
    parser.add_argument(
        "--repo-id", default="local/xekbc_{robot}", help="repo id pattern (default: local/xekbc_{robot})"
    )
    parser.add_argument("--target-fps", type=int, help="resample the demos to this frame rate")
    parser.add_argument(
        "--task",
        help="task string of every frame (default: 'imitate the demonstrated right-arm motion', or the "
        "left-arm or two-arm motion with --arm)",
    )
    add_arm_argument(parser)
    parser.add_argument(
        "--motion",
        choices=["imk", "ik", "jam"],
        default="imk",
        help="reconstruction that becomes observation.state/action (default imk)",
    )
    parser.add_argument(
        "--segment",
        action="append",
        type=_segment,
        default=[],
        metavar="START:STOP",
        help="one episode per segment (seconds) of every demo instead of one per demo (repeatable)",
    )
    parser.add_argument(
        "--environment-state",
        action="store_true",
        help="also store q_t as observation.environment_state (for LeRobot's ACT and Diffusion)",
    )
    parser.add_argument(
        "--merge",
        action="store_true",
        help="write one cross-embodiment dataset of every --robot (their joints in the shared joint-matrix "
        "layout, an observation.embodiment feature, per-robot names and statistics in meta/xekbc.json)",
    )
    parser.add_argument(
        "--velocity-frames",
        type=velocity_frames_value,
        default=DATASET_VELOCITY_FRAMES,
        metavar="K|auto",
        help="observation.xekbc_previous_state holds q_(t-K), the state K frames back (default auto: "
        "0.4 s, 12 frames at 30 fps; 1 is the paper's q_(t-1)): xekbc_ibc's velocity over K frames, which "
        "a policy trained on the dataset takes unless told another (docs/policy.md)",
    )
    parser.add_argument("--num-workers", type=int, default=1, help="processes converting demos in parallel")
    parser.add_argument("--force", action="store_true", help="replace existing datasets")
    parser.add_argument("--skip-bad", action="store_true", help="report demos that fail and convert the rest")
    parser.add_argument(
        "--push-to-hub", action="store_true", help="publish each dataset with LeRobot's push_to_hub"
    )
    parser.add_argument("--private", action="store_true", help="with --push-to-hub: private repositories")
    from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams

    solver = TrajectoryIMKParams().velocity_fraction
    add_imk_arguments(
        parser, f"; here velocity_fraction defaults to {DATASET_VELOCITY_FRACTION} (the solver's {solver:g})"
    )
    parser.add_argument(
        "--allow-infeasible",
        action="store_true",
        help="write motions the robot cannot execute (outside its limits or speeds, in collision); "
        "by default they are refused",
    )
    add_demo_arguments(
        parser, smoothing_help=f"{DATASET_SMOOTHING}; {SELECTION_SMOOTHING:g} with --select-by-energy"
    )
    add_calibration_argument(parser)
    add_selection_arguments(parser)
    parser.set_defaults(run=run)


def velocity_frames_value(text: str) -> int | str:
    """``--velocity-frames``' value: ``auto`` or an integer >= 1."""
    from dataset_builders.schema import AUTO_VELOCITY_FRAMES

    if text.strip().lower() == AUTO_VELOCITY_FRAMES:
        return AUTO_VELOCITY_FRAMES
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"an integer >= 1 or {AUTO_VELOCITY_FRAMES}, not {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    from dataset_builders.build import DEFAULT_TASK, BuildOptions, build_datasets
    from lerobot_xekbc.cli.retarget_cmd import retarget_params
    from lerobot_xekbc.outputs import output_folder

    check_option("--target-fps", args.target_fps, AT_LEAST_1, integer=True)
    check_option("--num-workers", args.num_workers, AT_LEAST_1, integer=True)
    check_arm_options(args)
    if args.smooth is None:
        args.smooth = SELECTION_SMOOTHING if args.select_by_energy else DATASET_SMOOTHING
    output_folder(args.out)
    if args.push_to_hub and args.repo_id.startswith("local/"):
        raise XekbcError(
            "--push-to-hub needs a --repo-id with your Hub user or organisation, e.g. 'me/xekbc_{robot}'"
        )
    options = BuildOptions(
        repo_id=args.repo_id,
        fps=args.target_fps,
        task=args.task or DEFAULT_TASK,
        bimanual=args.arm == "both",
        merge=args.merge,
        motion=args.motion,
        segments=tuple(args.segment),
        environment_state=args.environment_state,
        velocity_frames=args.velocity_frames,
        num_workers=args.num_workers,
        force=args.force,
        skip_bad=args.skip_bad,
        allow_infeasible=args.allow_infeasible,
        demo_options=demo_options(args),
        params=retarget_params(args, DATASET_TRAJECTORY_DEFAULTS),
    )
    if args.merge and args.select_by_energy:
        raise XekbcError("--merge with --select-by-energy: build the merged dataset with one --motion")
    paths = resolve_hub_paths(args.paths, args)
    if args.select_by_energy:
        from lerobot_xekbc.cli.selection_options import build_selected

        report = build_selected(paths, args, options)
    elif args.calibration is not None:
        report = _build_from_cameras([Path(p) for p in paths], args, options)
    else:
        report = build_datasets(paths, args.robots, args.out, options)
    for demo, reason in report.skipped.items():
        print(f"skipped {demo}: {reason}")
    for robot, root in report.datasets.items():
        print(
            f"{robot}: {report.repo_ids[robot]} -> {root} ({report.frames[robot]} frames, {report.episodes} episodes)"
        )
    for robot, places in report.jumps.items():
        for place in places:
            print(f"warning: {robot}: {place}")
    if report.jumps:
        print(_jump_advice())
    if args.push_to_hub:
        from dataset_builders.hub import push_dataset

        for robot, root in report.datasets.items():
            push_dataset(root, report.repo_ids[robot], private=args.private)
            print(f"pushed {report.repo_ids[robot]}")
    return 0


def _jump_advice() -> str:
    from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams

    return (
        "  a jump is the retargeting changing between two ways of reaching a pose the arm cannot attain; "
        "the motion is executable, but a policy follows it poorly. A larger --imk acceleration_weight "
        f"(default {TrajectoryIMKParams().acceleration_weight:g}; 1e-6 removed the SO-101's) smooths it "
        '(docs/datasets.md, "Jumps")'
    )


def _build_from_cameras(folders: list[Path], args: argparse.Namespace, options):  # noqa: ANN001, ANN202
    """The datasets of one capture's camera folders: triangulated and prepared as retarget, demo-info
    and gap read them, retargeted to each robot, one episode per robot."""
    from dataset_builders.build import write_datasets
    from dataset_builders.episodes import from_results, pair_from_results
    from lerobot_xekbc.cli.demo_options import arms_of
    from lerobot_xekbc.demonstration import arm_demonstrations
    from lerobot_xekbc.kinematics import load_card
    from lerobot_xekbc.retarget.retarget import retarget

    for option, given in (("--segment", args.segment), ("--target-fps", args.target_fps)):
        if given:
            raise XekbcError(
                f"{option} is not taken with --calibration; triangulate first (xekbc triangulate CAMDIR ... "
                f"--calibration FILE --out DIR) and build the datasets from DIR with {option}"
            )
    cards = [load_card(robot) for robot in args.robots]  # unknown robots fail before any work
    demos = arm_demonstrations(camera_folders_demonstration(folders, args), arms_of(args))
    results = {
        arm: {card.name: retarget(d, card, options.params) for card in cards} for arm, d in demos.items()
    }
    if options.bimanual:
        episode = pair_from_results(demos, results)
    else:
        (arm,) = demos
        episode = from_results(demos[arm], results[arm])
    if options.merge:
        from dataset_builders.merged import write_merged_dataset

        return write_merged_dataset([episode], cards, args.out, options)
    return write_datasets([episode], cards, args.out, options)
