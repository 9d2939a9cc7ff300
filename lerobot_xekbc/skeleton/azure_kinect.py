"""Azure Kinect Body Tracking JSON (the SDK's offline_processor output) -> :class:`Body25Sequence`.

Joint positions are millimetres in the depth camera frame (x right, y down, z forward); the world
frame is x = camera z (forward), y = -camera x (left), z = -camera y (up), in metres. The 32 joints
map to BODY25 by :data:`BODY25_FROM_AZURE`; small toes and heels have no Azure counterpart.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import (
    NUM_HAND_KEYPOINTS,
    Body25Sequence,
    build_sequence,
    hand_index,
    index,
    largest_candidate,
    missing_points,
    remap,
    require_finite,
)

AZURE_JOINT_NAMES: tuple[str, ...] = (
    "PELVIS",
    "SPINE_NAVEL",
    "SPINE_CHEST",
    "NECK",
    "CLAVICLE_LEFT",
    "SHOULDER_LEFT",
    "ELBOW_LEFT",
    "WRIST_LEFT",
    "HAND_LEFT",
    "HANDTIP_LEFT",
    "THUMB_LEFT",
    "CLAVICLE_RIGHT",
    "SHOULDER_RIGHT",
    "ELBOW_RIGHT",
    "WRIST_RIGHT",
    "HAND_RIGHT",
    "HANDTIP_RIGHT",
    "THUMB_RIGHT",
    "HIP_LEFT",
    "KNEE_LEFT",
    "ANKLE_LEFT",
    "FOOT_LEFT",
    "HIP_RIGHT",
    "KNEE_RIGHT",
    "ANKLE_RIGHT",
    "FOOT_RIGHT",
    "HEAD",
    "NOSE",
    "EYE_LEFT",
    "EAR_LEFT",
    "EYE_RIGHT",
    "EAR_RIGHT",
)
"""The 32 joints of k4abt, in SDK order (used when a file carries no ``joint_names``)."""

BODY25_FROM_AZURE: Mapping[str, str] = {
    "Nose": "NOSE",
    "Neck": "NECK",
    "RShoulder": "SHOULDER_RIGHT",
    "RElbow": "ELBOW_RIGHT",
    "RWrist": "WRIST_RIGHT",
    "LShoulder": "SHOULDER_LEFT",
    "LElbow": "ELBOW_LEFT",
    "LWrist": "WRIST_LEFT",
    "MidHip": "PELVIS",
    "RHip": "HIP_RIGHT",
    "RKnee": "KNEE_RIGHT",
    "RAnkle": "ANKLE_RIGHT",
    "LHip": "HIP_LEFT",
    "LKnee": "KNEE_LEFT",
    "LAnkle": "ANKLE_LEFT",
    "REye": "EYE_RIGHT",
    "LEye": "EYE_LEFT",
    "REar": "EAR_RIGHT",
    "LEar": "EAR_LEFT",
    "LBigToe": "FOOT_LEFT",
    "RBigToe": "FOOT_RIGHT",
}
"""BODY25 keypoint -> Azure joint; LSmallToe, LHeel, RSmallToe and RHeel stay missing."""

HAND_FROM_AZURE: Mapping[str, str] = {
    "Wrist": "WRIST_RIGHT",
    "MiddleMCP": "HAND_RIGHT",
    "MiddleTip": "HANDTIP_RIGHT",
    "ThumbTip": "THUMB_RIGHT",
}
"""OpenPose right-hand keypoint -> Azure joint; the other 17 hand keypoints stay missing."""

CONFIDENCE_FROM_LEVEL: tuple[float, ...] = (0.0, 0.5, 1.0, 1.0)
"""k4abt confidence level (NONE, LOW, MEDIUM, HIGH) -> confidence; MEDIUM is the SDK's best so far."""

_STANDARD_RATES = (5.0, 15.0, 30.0)


def _body_points(body: Any, joints: int, where: str) -> tuple[int | None, np.ndarray]:
    if not isinstance(body, dict):
        raise DemoFormatError(f"{where}: a body must be a JSON object")
    body_id = body.get("body_id")
    if body_id is not None and (isinstance(body_id, bool) or not isinstance(body_id, int)):
        raise DemoFormatError(f"{where}: body_id must be an integer, got {body_id!r:.40}")
    positions = body.get("joint_positions")
    if not isinstance(positions, list) or not all(
        isinstance(p, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
        for p in positions
    ):
        raise DemoFormatError(f"{where}: joint_positions must be {joints} [x, y, z] number lists")
    try:
        xyz = np.asarray(positions, dtype=np.float64)
    except (ValueError, OverflowError):
        raise DemoFormatError(
            f"{where}: joint_positions must be {joints} [x, y, z] lists of floats"
        ) from None
    if xyz.shape != (joints, 3):
        why = (
            f"{len(positions)} joints, joint_names lists {joints}"
            if len(positions) != joints
            else f"expected ({joints}, 3)"
        )
        raise DemoFormatError(f"{where}: joint_positions has shape {xyz.shape}: {why}")
    conf = np.ones(joints)
    if body.get("confidence_level") is not None:
        try:
            levels = np.asarray(body["confidence_level"], dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise DemoFormatError(f"{where}: confidence_level must be a list of integers 0..3") from None
        if levels.shape != (joints,) or not np.isin(levels, np.arange(len(CONFIDENCE_FROM_LEVEL))).all():
            raise DemoFormatError(
                f"{where}: confidence_level must be {joints} integers 0..3 (NONE, LOW, MEDIUM, HIGH)"
            )
        conf = np.asarray(CONFIDENCE_FROM_LEVEL)[levels.astype(int)]
    return body_id, np.concatenate([xyz, conf[:, None]], axis=1)


MAX_INSERTED_FRAMES = 100_000
"""Most dropped frames timestamp gaps may insert, whatever the gap option."""


def _slots(
    timestamps: list[Any], fps: float | None, max_gap_frames: int | None, where: Callable[[int], str]
) -> tuple[list[int], float, list[str]]:
    """Frame slot of each frame entry, the frame rate and notes (dropped frames become missing slots).

    A timestamp gap of more than ``max_gap_frames`` frames (None: no limit but
    :data:`MAX_INSERTED_FRAMES` in all) is refused before anything is allocated.
    """
    if fps is not None:
        return list(range(len(timestamps))), float(fps), [f"fps {float(fps):g} from the fps option"]
    in_file_order = list(range(len(timestamps)))
    try:
        stamps = np.asarray(timestamps, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        stamps = np.full(len(timestamps), np.nan)
    if stamps.ndim != 1:
        stamps = np.full(len(timestamps), np.nan)
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(stamps)
    if len(stamps) < 2 or not np.isfinite(stamps).all() or not (steps > 0).all():
        why = "fewer than two frames" if len(stamps) < 2 else "timestamps absent or not increasing"
        return in_file_order, 30.0, [f"fps 30 assumed ({why}); pass fps="]
    step = float(np.median(steps))
    rate = 1e6 / step
    near = min(_STANDARD_RATES, key=lambda r: abs(r - rate))
    if abs(near - rate) <= 0.02 * near:
        rate, step = near, 1e6 / near
    with np.errstate(over="ignore", invalid="ignore"):
        position = np.rint((stamps - stamps[0]) / step)
    if not np.isfinite(position).all() or (np.diff(position) <= 0).any():
        return (
            in_file_order,
            rate,
            [f"fps {rate:g} from timestamps; irregular timestamps, frames kept in file order"],
        )
    dropped = float(position[-1]) + 1 - len(position)
    jumps = np.diff(position) - 1
    worst = int(np.argmax(jumps))
    if max_gap_frames is not None and jumps[worst] > max_gap_frames:
        raise DemoFormatError(
            f"{where(worst + 1)}: timestamp {timestamps[worst + 1]} leaves {jumps[worst]:.0f} dropped frames after the "
            f"previous one at {rate:g} fps, more than max_gap_frames {max_gap_frames} can fill"
        )
    if dropped > MAX_INSERTED_FRAMES:
        raise DemoFormatError(
            f"{where(worst + 1)}: the timestamps leave {dropped:.0f} dropped frames at {rate:g} fps "
            f"(at most {MAX_INSERTED_FRAMES}); the largest gap, {jumps[worst]:.0f} frames, ends here"
        )
    notes = [f"fps {rate:g} from the median timestamp interval ({step:.0f} us)"]
    if dropped:
        notes.append(f"{dropped:.0f} dropped frames (timestamp gaps) inserted as missing")
    return position.astype(int).tolist(), rate, notes


def azure_kinect_from_dict(
    doc: Any,
    *,
    source: str = "<azure kinect json>",
    body: str | int = "first",
    fps: float | None = None,
    max_gap_frames: int | None = None,
) -> Body25Sequence:
    """Convert an already parsed Azure Kinect body tracking document (see :func:`read_azure_kinect`)."""
    if not isinstance(doc, dict) or not isinstance(doc.get("frames"), list):
        raise DemoFormatError(f"{source}: not an Azure Kinect body tracking file (no 'frames' list)")
    notes = []
    names = doc.get("joint_names")
    if names is None:
        names = list(AZURE_JOINT_NAMES)
        notes.append("no joint_names in the file; the SDK's 32-joint order assumed")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise DemoFormatError(f"{source}: joint_names must be a list of strings")
    lookup = {n.upper(): i for i, n in enumerate(names)}
    absent = sorted({*BODY25_FROM_AZURE.values(), *HAND_FROM_AZURE.values()} - set(lookup))
    if absent:
        raise DemoFormatError(
            f"{source}: joint_names lacks {', '.join(absent)}; joints in the file: {', '.join(names)}"
        )
    if body not in ("first", "largest") and (
        isinstance(body, bool) or not isinstance(body, (int, np.integer))
    ):
        raise DemoFormatError(f"body must be 'first', 'largest' or an integer body_id, got {body!r}")

    frames = doc["frames"]
    if not frames:
        raise DemoFormatError(f"{source}: 'frames' is empty")
    per_frame: list[list[tuple[Any, np.ndarray]]] = []
    for i, frame in enumerate(frames):
        if not isinstance(frame, dict):
            raise DemoFormatError(f"{source}: frames[{i}] is not a JSON object")
        bodies = frame.get("bodies") or []
        where = f"{source}: frames[{i}] (frame_id {frame.get('frame_id', '?')})"
        if not isinstance(bodies, list):
            raise DemoFormatError(f"{where}: 'bodies' must be a list")
        entries = []
        for b, entry in enumerate(bodies):
            body_id, points = _body_points(entry, len(names), f"{where}, bodies[{b}]")
            require_finite(points[None], names, lambda _f, w=f"{where}, body_id {body_id}": w)
            entries.append((body_id, points))
        per_frame.append(entries)

    ids = [bid for entries in per_frame for bid, _ in entries]
    if not ids:
        raise DemoFormatError(f"{source}: no body was tracked in any of the {len(frames)} frames")
    if body == "largest":
        chosen = [
            entries[largest_candidate([p for _, p in entries])][1] if entries else None
            for entries in per_frame
        ]
        notes.append("the largest body (bounding-box diagonal) taken in each frame")
    else:
        wanted = ids[0] if body == "first" else int(body)
        if wanted not in ids:
            raise DemoFormatError(
                f"{source}: body_id {wanted} does not occur; body ids present: {sorted(set(ids), key=str)}"
            )
        chosen = [next((p for bid, p in entries if bid == wanted), None) for entries in per_frame]
        absent_frames = sum(c is None for c in chosen)
        notes.append(
            f"body_id {wanted} selected"
            + (f", absent in {absent_frames} frames (missing)" if absent_frames else "")
        )

    if max_gap_frames is not None and (
        isinstance(max_gap_frames, bool) or not isinstance(max_gap_frames, int) or max_gap_frames < 0
    ):
        raise DemoFormatError(
            f"max_gap_frames must be a non-negative integer or None, got {max_gap_frames!r}"
        )

    def where(i: int) -> str:
        return f"{source}: frames[{i}] (frame_id {frames[i].get('frame_id', '?')!r:.20})"

    slots, rate, rate_notes = _slots([f.get("timestamp_usec") for f in frames], fps, max_gap_frames, where)
    notes += rate_notes
    raw = missing_points(slots[-1] + 1, len(names))
    for slot, points in zip(slots, chosen, strict=True):
        if points is not None:
            raw[slot] = points
    kp = remap(raw, {index(b): lookup[a] for b, a in BODY25_FROM_AZURE.items()})
    hand = remap(raw, {hand_index(h): lookup[a] for h, a in HAND_FROM_AZURE.items()}, NUM_HAND_KEYPOINTS)
    notes += [
        "Azure joints mapped to BODY25 (MidHip = PELVIS, Neck = NECK, big toes = FOOT_*); small toes and heels missing",
        "hand_right: wrist, middle MCP, middle tip and thumb tip from WRIST/HAND/HANDTIP/THUMB_RIGHT; other hand keypoints missing",
        "camera frame (x right, y down, z forward, mm) converted to world x = z, y = -x, z = -y in metres",
    ]
    options = {"body": body, "fps": fps}
    return build_sequence(
        kp,
        fps=rate,
        units="mm",
        up="-y",
        fmt="azure_kinect",
        files=[source],
        options=options,
        notes=notes,
        hand_right=hand,
        units_from="the Azure Kinect format",
    )


def read_azure_kinect(
    path: str | Path,
    *,
    body: str | int = "first",
    fps: float | None = None,
    max_gap_frames: int | None = None,
) -> Body25Sequence:
    """Read an Azure Kinect body tracking JSON file.

    ``body``: 'first' (the first body id in the file, followed by id), 'largest' (per frame) or a
    body_id. ``fps``: default from the median timestamp interval (snapped to 5/15/30 within 2%).
    ``max_gap_frames``: longest timestamp gap (in frames) to insert as missing frames (None: any up
    to :data:`MAX_INSERTED_FRAMES`).
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (
        OSError,
        ValueError,
        RecursionError,
    ) as exc:  # ValueError: bad UTF-8, bad JSON, 4300+ digit integers
        raise DemoFormatError(f"{path}: not a readable JSON file ({exc})") from None
    return azure_kinect_from_dict(doc, source=str(path), body=body, fps=fps, max_gap_frames=max_gap_frames)
