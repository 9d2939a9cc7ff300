"""``xekbc triangulate``: OpenPose 2D folders of calibrated cameras -> an OpenPose 3D folder and a report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.skeleton.openpose import TRIANGULATION_REPORT
from lerobot_xekbc.validation import POSITIVE, Bound, check_option

PREFIX = "triangulated"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "triangulate",
        help="triangulate OpenPose 2D folders of two or more calibrated cameras",
        description="Synchronise the cameras' OpenPose 2D JSON files by frame number, associate the people "
        "across views, track the demonstrator and triangulate their BODY_25 keypoints (and right hand), "
        f"dropping outlier views; write an OpenPose 3D folder (every command reads it) with {TRIANGULATION_REPORT}.",
    )
    parser.add_argument(
        "camdirs",
        nargs="+",
        type=Path,
        metavar="CAMDIR",
        help="one OpenPose 2D folder per camera, or hub:USER/NAME (camera folders shared with push-demo)",
    )
    parser.add_argument(
        "--calibration",
        type=Path,
        help="Pose2Sim/anipose .toml, a .json of K, dist, R, t, a Qualisys .qca.txt, or OpenPose's camera .xml files "
        "(a folder); "
        "required unless the cameras come from the Hub with theirs",
    )
    parser.add_argument(
        "--out", type=Path, required=True, help="output folder (replaced if it is an earlier output)"
    )
    parser.add_argument(
        "--calibration-units",
        help="units of the calibration's translations (default: mm for OpenPose XML and Qualisys, m for TOML, "
        "JSON's 'units')",
    )
    parser.add_argument(
        "--fps", type=float, help="frame rate of the cameras (default: a shared capture's, else 30)"
    )
    parser.add_argument("--min-views", type=int, default=2, help="views a keypoint needs (default 2)")
    parser.add_argument(
        "--confidence", type=float, default=0.1, help="least OpenPose score a 2D keypoint needs (default 0.1)"
    )
    parser.add_argument(
        "--max-error",
        type=float,
        default=15.0,
        metavar="PX",
        help="largest reprojection error of an inlier view in pixels (default 15)",
    )
    parser.add_argument(
        "--temporal-window",
        type=int,
        default=2,
        metavar="FRAMES",
        help="where a keypoint's views disagree, prefer the answer nearest its median over this many frames "
        "either side (default 2; 0: each frame on its own)",
    )
    parser.add_argument(
        "--association",
        type=float,
        default=25.0,
        metavar="PX",
        help="largest median epipolar distance of one person's detections in two views (default 25)",
    )
    parser.add_argument(
        "--person",
        default="most-views",
        help="demonstrator: most-views (the person with the most camera detections, default), largest (the one "
        "who looks largest to the cameras), centre (the one nearest the rig centre) or a track id from an earlier "
        "report",
    )
    parser.add_argument("--model", default="auto", help="keypoint model: auto, BODY_25, BODY_25B, COCO")
    parser.add_argument("--up", default="auto", help="up axis of the calibration's world: auto, z, -y, ...")
    parser.add_argument(
        "--offsets",
        help="comma-separated frame offsets, one per CAMDIR (common frame = file number + offset), e.g. 0,-3",
    )
    parser.add_argument(
        "--rrd",
        type=Path,
        help="also write a Rerun recording: the cameras at their poses, the 2D detections in their image planes, "
        "the skeleton in 3D and the reprojection errors",
    )
    parser.set_defaults(run=run)


def _offsets(text: str | None, count: int) -> tuple[int, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise XekbcError(
            f"--offsets {text}: must be comma-separated integers, one per camera folder"
        ) from None
    if len(values) != count:
        raise XekbcError(
            f"--offsets {text}: {len(values)} offsets for {count} camera folders; give one per folder"
        )
    return values


def _check_out(out: Path) -> None:
    if out.exists() and (
        not out.is_dir() or (any(out.iterdir()) and not (out / TRIANGULATION_REPORT).exists())
    ):
        raise XekbcError(
            f"--out {out}: exists and is not an earlier triangulation output; choose a new folder"
        )


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.cli.demo_options import resolve_hub_paths
    from lerobot_xekbc.outputs import OutputSet
    from lerobot_xekbc.skeleton import write_openpose_folder
    from lerobot_xekbc.skeleton.multiview import SINGLE_VIEW_MESSAGE, TriangulationOptions, triangulate_views

    args.camdirs = resolve_hub_paths(args.camdirs, args, cameras_only=True)
    if args.calibration is None:
        raise XekbcError(
            "--calibration FILE is required: the cameras' calibration (or cameras shared on the Hub)"
        )
    check_option("--fps", args.fps, POSITIVE)
    check_option("--min-views", args.min_views, Bound(minimum=2), integer=True)
    check_option("--confidence", args.confidence, Bound(minimum=0, maximum=1))
    check_option("--max-error", args.max_error, POSITIVE)
    check_option("--association", args.association, POSITIVE)
    check_option("--temporal-window", args.temporal_window, Bound(minimum=0), integer=True)
    if len(args.camdirs) < 2:
        raise XekbcError(f"{args.camdirs[0]}: {SINGLE_VIEW_MESSAGE}")
    _check_out(args.out)
    options = TriangulationOptions(
        min_views=args.min_views,
        min_confidence=args.confidence,
        max_error_px=args.max_error,
        association_px=args.association,
        temporal_window=args.temporal_window,
        person=args.person,
        model=args.model.upper().replace("-", "_") if args.model.lower() != "auto" else "auto",
        fps=30.0 if args.fps is None else args.fps,
        up=args.up,
        offsets=_offsets(args.offsets, len(args.camdirs)),
        calibration_units=args.calibration_units,
    )
    capture = triangulate_views(args.camdirs, args.calibration, options)
    report = capture.report
    with OutputSet() as outputs:  # the folder and the recording are moved in together, or neither
        tmp = outputs.stage(args.out)
        write_openpose_folder(capture.sequence, tmp, prefix=PREFIX, units="mm", up="z")
        (tmp / TRIANGULATION_REPORT).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
        if args.rrd:
            from lerobot_xekbc.demonstration.capture_recording import record_capture

            out, rrd = args.out.resolve(), args.rrd.resolve()
            target = tmp / rrd.relative_to(out) if rrd.is_relative_to(out) else outputs.stage(args.rrd)
            target.parent.mkdir(parents=True, exist_ok=True)
            record_capture(capture, target)
    print(format_report(report, args.out))
    if args.rrd:
        print(f"  recording: {args.rrd}  (open with: rerun {args.rrd})")
    return 0


def format_report(report: dict, out: Path) -> str:
    """The report's headline figures as a few lines."""
    person = report["person"]
    lines = [
        f"wrote {report['frames']} frames (from file frame {report['first_frame']}) to {out} "
        f"and {out / TRIANGULATION_REPORT}",
        f"  demonstrator: {person['why']}; {len(person['tracks'])} people tracked",
        f"  frames lost: {report['frames_dropped']['count']}"
        + (
            f" ({', '.join(f'{a}..{b}' for a, b in report['frames_dropped']['demonstrator_lost'][:5])})"
            if report["frames_dropped"]["count"]
            else ""
        ),
    ]
    for cam in report["cameras"]:
        err = cam["error_px_used"]
        med = "n/a" if err["median"] is None else f"{err['median']:.2f} px median, {err['p95']:.2f} px p95"
        lines.append(
            f"  {cam['camera']:<12} {cam['points_used']:>7} points used ({med}), "
            f"{cam['points_dropped_as_outliers']} dropped as outliers"
        )
    lines += [f"  note: {note}" for note in report["notes"]]
    return "\n".join(lines)


def add_calibration_argument(parser: argparse.ArgumentParser) -> None:
    """``--calibration``: the positional paths are OpenPose 2D camera folders of one capture."""
    parser.add_argument(
        "--calibration",
        type=Path,
        help="camera calibration (as for xekbc triangulate): the paths are OpenPose 2D folders of two or more "
        "cameras of one capture, triangulated with the default options first",
    )
    parser.add_argument(
        "--offsets", help="with --calibration: comma-separated frame offsets, one per camera folder"
    )


def camera_folders_demonstration(paths: list[Path], args: argparse.Namespace):  # noqa: ANN201
    """The demonstration of camera folders triangulated with ``args.calibration`` and prepared with
    the command's demonstration options (``--fps``, ``--model``, ``--person`` when it names a rule)."""
    from lerobot_xekbc.cli.demo_options import demo_options
    from lerobot_xekbc.demonstration import prepare
    from lerobot_xekbc.skeleton.multiview import PERSON_RULES, TriangulationOptions, triangulate_views

    options = demo_options(args)
    person = getattr(args, "person", None)
    model = getattr(args, "model", None)
    triangulation = TriangulationOptions(
        fps=getattr(args, "fps", None) or 30.0,
        person=person if person in PERSON_RULES or (person or "").isdigit() else "most-views",
        model=model.upper().replace("-", "_") if model and model.lower() != "auto" else "auto",
        offsets=_offsets(getattr(args, "offsets", None), len(paths)),
    )
    capture = triangulate_views(paths, args.calibration, triangulation)
    return prepare(capture.sequence, options, " + ".join(str(p) for p in paths))


def demonstration_from_args(paths: list[Path], args: argparse.Namespace, command: str):  # noqa: ANN201
    """The one demonstration a command reads: a file or folder, or with ``--calibration`` the
    OpenPose 2D folders of the cameras (triangulated first)."""
    from lerobot_xekbc.cli.demo_options import demo_options, resolve_hub_paths
    from lerobot_xekbc.demonstration import load_demonstration

    paths = resolve_hub_paths(paths, args)
    if getattr(args, "calibration", None) is not None:
        return camera_folders_demonstration(paths, args)
    if len(paths) > 1:
        raise XekbcError(
            f"{len(paths)} paths given; {command} reads one demonstration, or the OpenPose 2D folders of "
            "several cameras with --calibration FILE"
        )
    return load_demonstration(paths[0], demo_options(args))
