"""``xekbc make-demo``: synthesise a demonstration (circle either way, line, figure-eight) as capture files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.outputs import atomic_output, write_text
from lerobot_xekbc.validation import AT_LEAST_0, POSITIVE, Bound, check_option


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "make-demo",
        help="synthesise a demonstration",
        description="Write a synthetic right-arm demonstration (with --both-arms, both arms, the left one the "
        "mirror image of the right), made with the human arm model, as an OpenPose 3D folder or a TRC file. "
        "Same arguments, same files.",
    )
    parser.add_argument("out", type=Path, help="output folder (openpose) or .trc file; must not exist")
    parser.add_argument(
        "--motion",
        choices=["circle", "circle_cw", "line", "figure8"],
        default="circle",
        help="circle: counter-clockwise seen by the demonstrator, from the top; circle_cw: the same circle "
        "clockwise, from the same point",
    )
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--laps", type=float, default=2.0, help="repetitions of the motion")
    parser.add_argument("--height", type=float, default=1.70, help="demonstrator height in metres")
    parser.add_argument(
        "--jitter", type=float, default=0.006, help="keypoint noise standard deviation in metres"
    )
    parser.add_argument("--dropped", type=int, default=4, help="number of short runs of missing keypoints")
    parser.add_argument("--hand", action="store_true", help="7-DoF arm with right-hand keypoints")
    parser.add_argument(
        "--both-arms",
        action="store_true",
        help="the left arm moves too, the mirror image of the right (a mirrored circle); no left-hand keypoints",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--format", choices=["openpose", "trc"], default="openpose")
    parser.add_argument("--decimals", type=int, help="round the written numbers (OpenPose: millimetres)")
    parser.add_argument(
        "--truth", type=Path, help="also write the true joint angles and segment lengths (JSON)"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.demonstration.synthetic import synthesize_demo
    from lerobot_xekbc.skeleton import write_openpose_folder, write_trc

    for option, value, bound, integer in (
        ("--frames", args.frames, Bound(minimum=2), True),
        ("--fps", args.fps, POSITIVE, False),
        ("--laps", args.laps, POSITIVE, False),
        ("--height", args.height, POSITIVE, False),
        ("--jitter", args.jitter, AT_LEAST_0, False),
        ("--dropped", args.dropped, AT_LEAST_0, True),
        ("--decimals", args.decimals, AT_LEAST_0, True),
    ):
        check_option(option, value, bound, integer)
    out: Path = args.out
    if out.exists():
        raise XekbcError(f"{out} already exists; choose a new path")
    try:
        demo = synthesize_demo(
            args.motion,
            args.frames,
            args.fps,
            args.laps,
            args.height,
            args.jitter,
            args.dropped,
            args.hand,
            args.seed,
            both_arms=args.both_arms,
        )
    except ValueError as err:
        raise XekbcError(str(err)) from None
    with atomic_output(out) as target:
        if args.format == "openpose":
            write_openpose_folder(
                demo.sequence, target, prefix=args.motion, units="mm", decimals=args.decimals
            )
        else:
            write_trc(demo.sequence, target)
    if args.truth:
        truth = {
            "joint_names": list(demo.spec.joint_names),
            "q": demo.q.tolist(),
            "upper_arm_m": demo.spec.upper_arm,
            "forearm_m": demo.spec.forearm,
            "hand_m": demo.spec.hand,
            "fps": args.fps,
        }
        write_text(args.truth, json.dumps(truth))
    arms = " (both arms, mirrored)" if args.both_arms else ""
    print(f"wrote {demo.sequence.num_frames} frames of a synthetic {args.motion}{arms} to {out}")
    return 0
