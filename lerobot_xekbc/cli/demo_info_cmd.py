"""``xekbc demo-info``: load any demonstration, summarise it, optionally record it to Rerun."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_xekbc.cli.demo_options import add_demo_arguments
from lerobot_xekbc.cli.triangulate_cmd import add_calibration_argument, demonstration_from_args


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "demo-info",
        help="summarise a demonstration file",
        description="Read a demonstration (OpenPose 3D folder, TRC, BVH, Azure Kinect JSON), fit the human arm "
        "and print what was found.",
    )
    parser.add_argument(
        "path",
        type=Path,
        nargs="+",
        help="demonstration file or OpenPose folder; with --calibration, the OpenPose 2D folders of the cameras",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--rrd", type=Path, help="write a Rerun recording of the skeleton and arm angles here"
    )
    add_demo_arguments(parser)
    add_calibration_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.demonstration import summarize

    demo = demonstration_from_args(args.path, args, "demo-info")
    summary = summarize(demo)
    if args.rrd:
        from lerobot_xekbc.demonstration.recording import record_demonstration
        from lerobot_xekbc.outputs import write_with

        summary["rrd"] = str(write_with(args.rrd, lambda tmp: record_demonstration(demo, tmp)))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
    return 0


def format_summary(summary: dict) -> str:
    """The summary as a few readable lines."""
    lines = [
        f"{summary['path']}  ({summary['format']})",
        f"  {summary['frames']} frames at {summary['fps']:g} fps = {summary['duration_s']:g} s; "
        f"{summary['missing_keypoints']} missing keypoints"
        + (
            f" ({', '.join(f'{k} {n}' for k, n in summary['missing_by_keypoint'].items())})"
            if summary["missing_by_keypoint"]
            else ""
        ),
        f"  right arm: upper arm {summary['upper_arm_m']:.3f} m, forearm {summary['forearm_m']:.3f} m, "
        f"d_h = {summary['scale_constant_m']:.3f} m; elbow flexion {summary['elbow_flexion_deg'][0]:.1f}.."
        f"{summary['elbow_flexion_deg'][1]:.1f} deg",
        f"  {summary['dof']}-DoF arm angles (deg):",
    ]
    for name, (low, high) in summary["joint_range_deg"].items():
        lines.append(f"    {name:<15} {low:8.1f} .. {high:8.1f}")
    if summary["clamped_frames"] or summary["held_frames"]:
        lines.append(
            f"  {summary['clamped_frames']} frames clamped to joint limits, {summary['held_frames']} with a held angle"
        )
    lines += [f"  note: {note}" for note in summary["notes"]]
    if "rrd" in summary:
        lines.append(f"  recording: {summary['rrd']}  (open with: rerun {summary['rrd']})")
    return "\n".join(lines)
