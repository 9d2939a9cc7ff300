"""``xekbc sim-eval``: a policy checkpoint rolled out in PyBullet against its dataset's IMK reference."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sim-eval",
        help="roll a policy out in PyBullet and measure it against the IMK reference",
        description="Start the dataset's robot at an episode's first frame, feed the simulated joint state through "
        "the checkpoint's own pre/post-processors for the episode's length, and write metrics.json, "
        "ee_trajectory.png (Fig. 18), snapshots.png (Fig. 19), energy.png (Fig. 20, with --embodiment-model), "
        "rollout.npz and sim_eval.rrd into --out.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument(
        "--policy", type=Path, metavar="CKPT", help="a pretrained_model folder (any LeRobot policy)"
    )
    source.add_argument(
        "--replay", action="store_true", help="replay the episode's own actions open loop (no policy)"
    )
    parser.add_argument(
        "--dataset",
        type=Path,
        metavar="ROOT",
        help="the robot's dataset (default: the one the checkpoint was trained on)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--episode", type=int, default=0, help="episode index (default 0)")
    parser.add_argument(
        "--embodiment-model", type=Path, metavar="DIR", help="a trained human embodiment model"
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=0.03,
        metavar="M",
        help="end-effector tolerance in metres for success, every frame within it of its reference frame (default 0.03)",
    )
    parser.add_argument(
        "--substeps", type=int, default=8, help="physics steps per control period (default 8)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--robot", metavar="CARD", help="robot card name or .toml path (default: the robot the dataset names)"
    )
    parser.add_argument(
        "--zero-shot",
        action="store_true",
        help="drive a robot outside a cross-embodiment policy's set, placed in its shared layout "
        "(--dataset is that robot's own dataset)",
    )
    parser.add_argument(
        "--no-collision-guard",
        action="store_true",
        help="send the targets as commanded (default: each is kept inside the joint limits, out of the "
        "floor and of the robot itself by the collision guard)",
    )
    parser.add_argument(
        "--collision-margin",
        type=float,
        metavar="M",
        help="clearance in metres the collision guard keeps (default 0.005)",
    )
    parser.add_argument("--device", default="cpu", help="torch device of the policy (default cpu)")
    parser.add_argument("--no-rrd", action="store_true", help="skip the Rerun recording")
    parser.add_argument("--no-snapshots", action="store_true", help="skip the rendered snapshots")
    parser.set_defaults(run=run)


def target_summary(m: dict) -> str:
    """One line on the targets sent: frames into the floor or the robot, clearance, guard changes."""
    clearance = m["target_min_clearance_m"]
    text = (
        f"targets sent: {m['target_floor_frames']} frames into the floor, "
        f"{m['target_self_collision_frames']} into the robot itself, min clearance "
        + ("-" if clearance is None else f"{1000 * clearance:.1f} mm")
    )
    if not m["collision_guard"]:
        return text + " (collision guard off)"
    commanded = m["commanded_min_clearance_m"]
    return text + (
        f"; the collision guard changed {m['guard_changed_targets']} of {m['steps']} "
        f"(commanded: {m['commanded_floor_frames']} into the floor, "
        f"{m['commanded_self_collision_frames']} into itself, min clearance "
        + ("-" if commanded is None else f"{1000 * commanded:.1f} mm")
        + ")"
    )


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.errors import XekbcError
    from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M
    from lerobot_xekbc.outputs import output_folder
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval
    from lerobot_xekbc.validation import AT_LEAST_0, AT_LEAST_1, POSITIVE, check_option

    output_folder(args.out)
    check_option("--tolerance", args.tolerance, POSITIVE)
    check_option("--substeps", args.substeps, AT_LEAST_1, integer=True)
    check_option("--episode", args.episode, AT_LEAST_0, integer=True)
    margin = DEFAULT_MARGIN_M if args.collision_margin is None else args.collision_margin
    check_option("--collision-margin", margin, AT_LEAST_0)
    if args.replay and args.dataset is None:
        raise XekbcError("--replay needs --dataset ROOT")
    if args.zero_shot and (args.replay or args.dataset is None):
        raise XekbcError("--zero-shot needs --policy CKPT and --dataset ROOT of the robot to drive")
    options = SimEvalOptions(
        episode=args.episode,
        substeps=args.substeps,
        tolerance_m=args.tolerance,
        seed=args.seed,
        device=args.device,
        embodiment_model=args.embodiment_model,
        robot=args.robot,
        zero_shot=args.zero_shot,
        record=not args.no_rrd,
        snapshots=not args.no_snapshots,
        collision_guard=not args.no_collision_guard,
        collision_margin_m=margin,
    )
    report = sim_eval(None if args.replay else args.policy, args.dataset, args.out, options)
    m = report.metrics
    print(
        f"{m['robot']}: {m['steps']} steps ({m['reference_steps']} demonstrated), EE RMSE {1000 * m['ee_rmse_m']:.1f} mm "
        f"({m['ee_rmse_normalised']:.2f} of the path size), aligned distance {1000 * m['aligned_distance_m']:.1f} mm "
        f"({m['aligned_distance_normalised']:.2f}: {'follows' if m['follows'] else 'does not follow'} the reference), "
        f"shape error {m['shape_error']:.3f}, "
        f"joint RMSE {m['joint_rmse']:.3f} rad, peak speed {m['peak_joint_speed_ratio']:.2f} of the limit, "
        f"time to complete {m['time_to_complete_s']:.2f} s, {m['pace']:.2f} of the demonstration's"
        + ("" if m["completed"] else " (not completed)")
        + (f", energy mean {m['energy_mean']:.3f}" if "energy_mean" in m else "")
    )
    if m["peak_target_speed_ratio"] > 1.0 + 1e-3:
        print(
            f"warning: the targets moved at up to {m['peak_target_speed_ratio']:.2f}x a joint's speed limit "
            "(the simulator's motors capped it; a real arm would be asked for more than it can do)",
            file=sys.stderr,
        )
    if "target_floor_frames" in m:
        print(target_summary(m))
    print("wrote " + ", ".join(str(f) for f in report.files))
    return 0
