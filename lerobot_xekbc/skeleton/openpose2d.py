"""OpenPose 2D output of several cameras: one folder of per-frame JSON files per camera, synchronised
by the frame number in the file names.

A file's frame number is OpenPose's ``_<12 digits>_keypoints`` or, for names other tools gave, the
last number of the name (``cam01.0042.json`` -> 42). ``offsets`` shift a camera's numbers onto the
common clock (common frame = file number + offset).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import NUM_HAND_KEYPOINTS
from lerobot_xekbc.skeleton.openpose import read_people

_OPENPOSE_NUMBER = re.compile(r"_(\d{12})_keypoints$")
_LAST_NUMBER = re.compile(r"(\d+)(?!.*\d)")
MODEL_COUNTS = {25: "BODY_25 or BODY_25B", 18: "COCO"}
MAX_FRAMES = 1_000_000
"""Most common frames a synchronised capture may span (a corrupt file number would allocate more)."""


def frame_number(path: Path) -> int | None:
    """The frame number of a keypoint file's name, or None when it carries no number."""
    stem = path.name[: -len(".json")] if path.name.lower().endswith(".json") else path.stem
    match = _OPENPOSE_NUMBER.search(stem) or _LAST_NUMBER.search(stem)
    return int(match.group(1)) if match else None


@dataclass(frozen=True, eq=False)
class CameraView:
    """One camera's 2D detections: per file its frame number and people as padded arrays.

    ``body`` (F, P, K, 3) and ``hand`` (F, P, 21, 3) or None hold x, y (px) and confidence; absent
    people and undetected keypoints have confidence 0.
    """

    folder: Path
    numbers: np.ndarray  # (F,) frame numbers from the file names
    files: tuple[str, ...]
    body: np.ndarray
    hand: np.ndarray | None

    @property
    def name(self) -> str:
        """The folder's name (what calibration cameras are matched against)."""
        return self.folder.name

    @property
    def keypoint_count(self) -> int:
        """Keypoints per person (25: BODY_25 / BODY_25B, 18: COCO)."""
        return int(self.body.shape[2])


def _points(value: object, path: Path, where: str) -> np.ndarray | None:
    if value is None or (isinstance(value, list) and not value):
        return None
    try:
        arr = np.asarray(value) if isinstance(value, list) else None
    except (ValueError, TypeError, OverflowError):  # nested lists of unequal lengths
        arr = None
    if arr is None or arr.ndim != 1 or arr.dtype.kind not in "iuf":
        raise DemoFormatError(f"{path}: {where} must be a flat list of numbers")
    arr = arr.astype(np.float64)
    if arr.size % 3:
        raise DemoFormatError(f"{path}: {where} has {arr.size} numbers, not a multiple of 3 (x, y, score)")
    arr = arr.reshape(-1, 3)
    bad = ~np.isfinite(arr).all(axis=1) & (arr[:, 2] != 0)
    if bad.any() or (arr[:, 2] < 0).any() or not np.isfinite(arr[:, 2]).all():
        k = int(np.argmax(bad | ~(arr[:, 2] >= 0)))
        raise DemoFormatError(
            f"{path}: {where} keypoint {k} is {arr[k].tolist()} (non-finite or negative score)"
        )
    arr[arr[:, 2] == 0] = 0.0
    return arr


def _read_file(path: Path) -> list[tuple[np.ndarray, np.ndarray | None]]:
    out = []
    for i, person in enumerate(read_people(path)):
        body = _points(person.get("pose_keypoints_2d"), path, f"people[{i}].pose_keypoints_2d")
        if body is None:
            if person.get("pose_keypoints_3d"):
                raise DemoFormatError(
                    f"{path}: people[{i}] has 3D keypoints (pose_keypoints_3d) but no pose_keypoints_2d; "
                    "read a 3D folder directly (xekbc demo-info FOLDER), it needs no triangulation"
                )
            continue
        if len(body) not in MODEL_COUNTS:
            raise DemoFormatError(
                f"{path}: people[{i}].pose_keypoints_2d has {len(body)} keypoints; supported are 25 "
                "(BODY_25, BODY_25B) and 18 (COCO)"
            )
        hand = _points(person.get("hand_right_keypoints_2d"), path, f"people[{i}].hand_right_keypoints_2d")
        if hand is not None and len(hand) != NUM_HAND_KEYPOINTS:
            raise DemoFormatError(
                f"{path}: people[{i}].hand_right_keypoints_2d has {len(hand)} keypoints, expected {NUM_HAND_KEYPOINTS}"
            )
        out.append((body, hand))
    return out


def keypoint_files_2d(folder: Path) -> list[Path]:
    """A camera folder's keypoint files: ``*_keypoints.json`` if there are any, else every ``*.json``."""
    files = sorted(folder.glob("*_keypoints.json")) or sorted(folder.glob("*.json"))
    return files


def read_camera_folder(folder: str | Path) -> CameraView:
    """Read one camera's folder of OpenPose 2D JSON files (frames by the number in their names)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DemoFormatError(f"{folder}: not a folder of OpenPose 2D keypoint JSON files")
    files = keypoint_files_2d(folder)
    if not files:
        raise DemoFormatError(f"{folder}: no *_keypoints.json (or *.json) files in this camera folder")
    numbers = []
    for f in files:
        n = frame_number(f)
        if n is None:
            raise DemoFormatError(
                f"{f}: the file name carries no frame number; the cameras are synchronised by it "
                "(OpenPose's _<12 digits>_keypoints, or a last number such as cam01.0042.json)"
            )
        numbers.append(n)
    order = np.argsort(numbers, kind="stable")
    files = [files[i] for i in order]
    numbers = [numbers[i] for i in order]
    for a, b, fa, fb in zip(numbers, numbers[1:], files, files[1:], strict=False):
        if a == b:
            raise DemoFormatError(
                f"{folder}: {fa.name} and {fb.name} carry the same frame number {a}; one folder must hold one camera"
            )
    parsed = [_read_file(f) for f in files]
    counts = {len(body): f for people, f in zip(parsed, files, strict=True) for body, _ in people}
    if not counts:
        raise DemoFormatError(f"{folder}: nobody was detected in any of the {len(files)} files")
    if len(counts) > 1:
        detail = ", ".join(f"{n} in {f.name}" for n, f in counts.items())
        raise DemoFormatError(
            f"{folder}: the number of keypoints per person changes between files ({detail})"
        )
    count = next(iter(counts))
    most = max(len(people) for people in parsed)
    body = np.zeros((len(files), most, count, 3))
    has_hand = any(hand is not None for people in parsed for _, hand in people)
    hand = np.zeros((len(files), most, NUM_HAND_KEYPOINTS, 3)) if has_hand else None
    for i, people in enumerate(parsed):
        for p, (b, h) in enumerate(people):
            body[i, p] = b
            if h is not None and hand is not None:
                hand[i, p] = h
    return CameraView(folder, np.asarray(numbers, dtype=np.int64), tuple(str(f) for f in files), body, hand)


@dataclass(frozen=True, eq=False)
class SyncedViews:
    """Camera views on one clock: ``slot[c]`` (F_c,) is each file's common frame index (0 = first frame)."""

    views: tuple[CameraView, ...]
    first_frame: int
    num_frames: int
    slots: tuple[np.ndarray, ...]
    report: dict
    notes: tuple[str, ...]

    def present(self) -> np.ndarray:
        """(C, T) True where camera c has a file for common frame t."""
        out = np.zeros((len(self.views), self.num_frames), dtype=bool)
        for c, slot in enumerate(self.slots):
            out[c, slot] = True
        return out


def synchronise(views: Sequence[CameraView], offsets: Sequence[int] | None = None) -> SyncedViews:
    """Put the cameras' files on one clock (frame number + the camera's offset) and report mismatches."""
    if offsets is None:
        offsets = [0] * len(views)
    if len(offsets) != len(views):
        raise DemoFormatError(
            f"{len(offsets)} frame offsets given for {len(views)} camera folders; give one per folder"
        )
    shifted = [v.numbers + int(o) for v, o in zip(views, offsets, strict=True)]
    first = int(min(s.min() for s in shifted))
    last = int(max(s.max() for s in shifted))
    if last - first + 1 > MAX_FRAMES:
        raise DemoFormatError(
            f"the cameras' frame numbers span {first}..{last}, more than {MAX_FRAMES} frames; a misnamed file or a wrong offset?"
        )
    notes, per_camera = [], []
    for v, s, o in zip(views, shifted, offsets, strict=True):
        lo, hi = int(s.min()), int(s.max())
        others = [t for t in shifted if t is not s]
        overlap = any(int(t.min()) <= hi and lo <= int(t.max()) for t in others)
        if others and not overlap:
            raise DemoFormatError(
                f"{v.folder}: frames {lo}..{hi} (offset {o}) share no frame with the other cameras; "
                "pass --offsets to align the cameras' frame numbers"
            )
        absent = sorted(set(range(first, last + 1)) - set(s.tolist()))
        per_camera.append(
            {
                "camera_folder": str(v.folder),
                "files": len(v.files),
                "offset": int(o),
                "frames": [lo, hi],
                "absent_frames": len(absent),
                "first_absent": absent[:10],
            }
        )
        if absent:
            notes.append(
                f"{v.name}: no file for {len(absent)} of the {last - first + 1} common frames (e.g. {absent[0]})"
            )
    counts = {len(v.files) for v in views}
    if len(counts) > 1:
        notes.append(
            "the cameras hold different numbers of files: "
            + ", ".join(f"{v.name} {len(v.files)}" for v in views)
        )
    report = {"first_frame": first, "last_frame": last, "cameras": per_camera}
    slots = tuple(s - first for s in shifted)
    return SyncedViews(tuple(views), first, last - first + 1, slots, report, tuple(notes))
