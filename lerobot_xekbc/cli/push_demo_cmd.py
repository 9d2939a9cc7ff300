"""``xekbc push-demo``: publish a demonstration (a 3D capture, or calibrated camera folders) on the Hub."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_xekbc.cli.triangulate_cmd import _offsets
from lerobot_xekbc.validation import POSITIVE, check_option


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "push-demo",
        help="publish a demonstration as a Hugging Face Hub dataset repo",
        description="Read a demonstration as every command does, then upload its files (a 3D capture, or the "
        "OpenPose 2D folders of calibrated cameras with their calibration) with a manifest and a card to the "
        "dataset repo --repo-id; anyone then reads it as hub:USER/NAME wherever a demonstration path is taken.",
    )
    parser.add_argument(
        "paths",
        type=Path,
        nargs="+",
        metavar="PATH",
        help="a demonstration file or OpenPose 3D folder; with --calibration, the OpenPose 2D folders of the "
        "cameras of one capture",
    )
    parser.add_argument("--repo-id", required=True, metavar="USER/NAME", help="the Hub dataset repo to write")
    parser.add_argument(
        "--calibration",
        type=Path,
        help="the cameras' calibration (as for xekbc triangulate): the paths are OpenPose 2D camera folders",
    )
    parser.add_argument(
        "--offsets", help="with --calibration: comma-separated frame offsets, one per camera folder"
    )
    parser.add_argument(
        "--fps",
        type=float,
        help="frame rate of OpenPose files, which carry none (default 30); stored with the demonstration",
    )
    parser.add_argument(
        "--format",
        choices=["openpose", "trc", "bvh", "azure_kinect"],
        help="input format (default: from the path)",
    )
    parser.add_argument(
        "--units", help="3D capture: coordinate units the readers are to take (auto, m, mm, ...)"
    )
    parser.add_argument("--up", help="3D capture: up axis of the file (auto, y, z, ...)")
    parser.add_argument("--private", action="store_true", help="create the repo private")
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace a repo's files even when it holds no shared demonstration",
    )
    parser.add_argument("--message", help="commit message (default: what the demonstration is)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.demonstration.hub import push_demonstration
    from lerobot_xekbc.errors import XekbcError

    check_option("--fps", args.fps, POSITIVE)
    if args.calibration is None and args.offsets is not None:
        raise XekbcError("--offsets is for camera folders; give --calibration FILE with them")
    if args.calibration is not None and args.units or args.up or args.format:
        raise XekbcError(
            "--units, --up and --format are for a 3D capture, not camera folders with --calibration"
        )
    pushed = push_demonstration(
        args.paths,
        args.repo_id,
        calibration=args.calibration,
        fps=args.fps,
        offsets=_offsets(args.offsets, len(args.paths)),
        format=args.format,
        reader_options={"units": args.units, "up": args.up},
        private=args.private,
        force=args.force,
        commit_message=args.message,
    )
    manifest = pushed.manifest
    what = (
        f"{len(manifest['cameras'])} camera folders and their calibration"
        if manifest["kind"] == "cameras"
        else f"a {manifest['format']} capture"
    )
    print(
        f"pushed {what} ({manifest['frames']} frames at {manifest['fps']:g} fps, {len(pushed.files)} files) "
        f"to {pushed.repo_id}: {pushed.url}"
    )
    print(f"  read it with: xekbc demo-info hub:{pushed.repo_id}")
    return 0
