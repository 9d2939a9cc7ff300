"""Command-line options shared by every command that reads demonstrations."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from lerobot_xekbc.demonstration import (
    AUTO_SMOOTHING,
    DEFAULT_MAX_GAP_FRAMES,
    DEFAULT_SMOOTHING,
    DemonstrationOptions,
)
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.validation import AT_LEAST_0, POSITIVE, check_option


def add_demo_arguments(parser: argparse.ArgumentParser, smoothing_help: str | None = None) -> None:
    """Reader and preparation options (format, units, up axis, fps, person, gaps, smoothing, DoF).

    ``smoothing_help`` names a command's own ``--smooth`` default, which it resolves itself (the
    option is then None when not given); without it the default is ``DEFAULT_SMOOTHING``."""
    group = parser.add_argument_group("reading demonstrations")
    group.add_argument(
        "--format",
        choices=["openpose", "trc", "bvh", "azure_kinect"],
        help="input format (default: from the path)",
    )
    group.add_argument(
        "--fps", type=float, help="frame rate of OpenPose folders (their files carry none; default 30)"
    )
    group.add_argument("--units", help="coordinate units: auto, m, cm, mm (or inch for BVH)")
    group.add_argument("--up", help="up axis of the file: auto, x, y, z, -y, ...")
    group.add_argument(
        "--person",
        help="OpenPose 3D: 'largest' or a person_id; camera folders: most-views, largest, centre or a track id",
    )
    group.add_argument("--model", help="OpenPose keypoint model: auto, BODY_25, BODY_25B, COCO")
    group.add_argument(
        "--max-gap",
        type=int,
        default=DEFAULT_MAX_GAP_FRAMES,
        help=f"longest run of missing frames to interpolate (default {DEFAULT_MAX_GAP_FRAMES})",
    )
    group.add_argument(
        "--smooth",
        type=smoothing_value,
        default=None if smoothing_help else DEFAULT_SMOOTHING,
        metavar="HZ|auto",
        help="low-pass cut-off in Hz, 0 to keep the keypoints as read, or auto to choose it from the "
        f"keypoints' noise and motion (default {smoothing_help or DEFAULT_SMOOTHING})",
    )
    group.add_argument(
        "--dof",
        type=int,
        choices=[5, 7],
        default=5,
        help="human arm model: 5 (body keypoints, as the paper) or 7 (needs hand keypoints)",
    )


def smoothing_value(text: str) -> float | str:
    """``--smooth``'s value: ``auto``, or a number of Hz (checked by :func:`demo_options`)."""
    if text.strip().lower() == AUTO_SMOOTHING:
        return AUTO_SMOOTHING
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a cut-off in Hz or {AUTO_SMOOTHING}, not {text!r}") from None


ARM_CHOICES = ("right", "left", "both")


def add_arm_argument(parser: argparse.ArgumentParser) -> None:
    """``--arm right|left|both``: which of the demonstrator's arms a command retargets."""
    parser.add_argument(
        "--arm",
        choices=ARM_CHOICES,
        default="right",
        help="the demonstrator's arm: right (default), left (fitted as the right arm of the body mirrored "
        "across its sagittal plane, driving the same robot arm) or both",
    )


def check_arm_options(args: argparse.Namespace) -> None:
    """Refuse options that take one arm together with ``--arm both``."""
    if getattr(args, "arm", "right") == "both" and getattr(args, "select_by_energy", False):
        raise XekbcError(
            "--select-by-energy scores one arm's motions; select for each arm (--arm left, --arm right)"
        )


def arms_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The arms ``--arm`` names, in LeRobot's bimanual order (left, right) for ``both``."""
    arm = getattr(args, "arm", "right")
    return ("left", "right") if arm == "both" else (arm,)


def demo_options(args: argparse.Namespace) -> DemonstrationOptions:
    """Options from parsed arguments; only reader options the user gave are passed on.

    Out-of-range numbers are refused by option name: ``--fps`` must be positive, ``--max-gap`` and
    ``--smooth`` at least 0 or ``auto`` (every number finite)."""
    check_option("--fps", getattr(args, "fps", None), POSITIVE)
    check_option("--max-gap", args.max_gap, AT_LEAST_0, integer=True)
    if args.smooth != AUTO_SMOOTHING:
        check_option("--smooth", args.smooth, AT_LEAST_0)
    reader: dict[str, object] = {}
    for key in ("fps", "units", "up", "model"):
        if getattr(args, key, None) is not None:
            reader[key] = getattr(args, key)
    if getattr(args, "person", None) is not None:
        reader["person"] = int(args.person) if args.person.lstrip("-").isdigit() else args.person
    return DemonstrationOptions(
        format=args.format,
        reader_options=reader,
        max_gap_frames=args.max_gap,
        smoothing_hz=args.smooth or None,
        dof=args.dof,
        arm=arms_of(args)[-1],
    )


def resolve_hub_paths(
    paths: Sequence[str | Path], args: argparse.Namespace, cameras_only: bool = False
) -> list[str | Path]:
    """``paths`` with each ``hub:USER/NAME[@REVISION]`` fetched from the Hub (into its cache).

    A shared 3D capture becomes its file or folder, read with the options it was published with
    (``--fps``, ``--units``, ``--up``, ``--model``) where the command line gives none; shared camera
    folders become the folders, with ``--calibration``, ``--offsets`` and ``--fps`` from the share
    unless given, and must be the command's only path (``cameras_only``: a shared capture is refused)."""
    from lerobot_xekbc.demonstration.hub import READER_DEFAULTS, fetch_demonstration, is_hub_reference

    if not any(is_hub_reference(p) for p in paths):
        return list(paths)
    resolved: list[str | Path] = []
    for path in paths:
        if not is_hub_reference(path):
            resolved.append(path)
            continue
        shared = fetch_demonstration(str(path))
        if cameras_only and shared.kind != "cameras":
            raise XekbcError(
                f"{path}: a shared 3D capture ({shared.manifest.get('format')}), not camera folders; read it "
                "directly (xekbc demo-info, retarget, build-dataset, gap)"
            )
        if shared.kind == "cameras":
            if len(paths) > 1:
                raise XekbcError(
                    f"{path}: holds the camera folders of one capture; give it as the only demonstration"
                )
            if getattr(args, "calibration", None) is None:
                args.calibration = shared.calibration
            if getattr(args, "offsets", None) is None and shared.offsets:
                args.offsets = ",".join(map(str, shared.offsets))
        for key, value in shared.reader_options.items():
            if getattr(args, key, None) is not None or value is None:
                continue
            if len(paths) > 1:  # the options apply to every path: the readers' defaults are left unset
                if value in (READER_DEFAULTS.get(key), "auto"):
                    continue
                raise XekbcError(
                    f"{path}: published with --{key} {value}; with several demonstrations give --{key} "
                    "(it applies to each)"
                )
            setattr(args, key, value)
        resolved.extend(shared.paths)
    return resolved
