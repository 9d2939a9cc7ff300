"""OpenPose 3D output: a folder of per-frame ``*_keypoints.json`` files -> :class:`Body25Sequence`.

OpenPose writes one JSON file per frame; 3D keypoints (``--3d``) hold x, y, z, score per keypoint in
the camera calibration's unit and frame. Score 0 means missing (OpenPose writes 0, 0, 0, 0).
"""

from __future__ import annotations

import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import (
    BODY25_NAMES,
    HAND_NAMES,
    NUM_HAND_KEYPOINTS,
    Body25Sequence,
    build_sequence,
    derive_midpoint,
    largest_candidate,
    mark_missing,
    missing_points,
    remap,
    require_finite,
    unit_scale,
    up_rotation,
)
from lerobot_xekbc.skeleton.plausibility import shape_faults

OPENPOSE_MODELS: tuple[str, ...] = ("BODY_25", "BODY_25B", "COCO")

BODY_25B_NAMES: tuple[str, ...] = (
    "Nose",
    "LEye",
    "REye",
    "LEar",
    "REar",
    "LShoulder",
    "RShoulder",
    "LElbow",
    "RElbow",
    "LWrist",
    "RWrist",
    "LHip",
    "RHip",
    "LKnee",
    "RKnee",
    "LAnkle",
    "RAnkle",
    "UpperNeck",
    "HeadTop",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
)
COCO_NAMES: tuple[str, ...] = (
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
)

_MODEL_NAMES = {"BODY_25": BODY25_NAMES, "BODY_25B": BODY_25B_NAMES, "COCO": COCO_NAMES}
_COUNTS = {len(names) for names in _MODEL_NAMES.values()}
MAX_INSERTED_FRAMES = 100_000
"""Most missing frames the absent frame numbers of a folder may insert (about 150 MB), whatever the gap option."""
_FRAME_NUMBER = re.compile(r"(\d+)(?!.*\d)")
_SUFFIX = "_keypoints.json"
TRIANGULATION_REPORT = "triangulation_report.json"
"""Written by ``xekbc triangulate`` beside its OpenPose 3D files; its ``fps`` is the cameras' frame rate."""
DEFAULT_FPS = 30.0
"""Frame rate of an OpenPose folder when neither the user nor a triangulation report gives one."""


def _mapping_to_body25(names: Sequence[str]) -> dict[int, int]:
    return {BODY25_NAMES.index(n): i for i, n in enumerate(names) if n in BODY25_NAMES}


@dataclass(frozen=True)
class _Person:
    person_id: int
    pose: np.ndarray | None  # (K, 4) in file units, or None when the file has no 3D pose for them
    hand: np.ndarray | None  # (21, 4) or None
    has_2d: bool


def natural_key(name: str) -> tuple:
    """Sort key that orders embedded numbers by value (frame_2 before frame_10)."""
    return tuple(
        (0, int(tok), "") if tok.isdigit() else (1, 0, tok.lower()) for tok in re.split(r"(\d+)", name) if tok
    )


def keypoint_files(folder: str | Path) -> list[Path]:
    """The folder's ``*_keypoints.json`` files in natural (frame-number) order."""
    return sorted(Path(folder).glob(f"*{_SUFFIX}"), key=lambda p: natural_key(p.name))


def _keypoint_array(value: object, path: Path, where: str, per_point: int = 4) -> np.ndarray | None:
    if value is None or (isinstance(value, list) and len(value) == 0):
        return None
    if not isinstance(value, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        raise DemoFormatError(f"{path}: {where} must be a flat list of numbers")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except OverflowError:
        raise DemoFormatError(f"{path}: {where} holds a number too large for a float") from None
    if arr.size % per_point:
        what = "x, y, z, score" if per_point == 4 else "x, y, score"
        raise DemoFormatError(
            f"{path}: {where} has {arr.size} numbers, not a multiple of {per_point} ({what} per keypoint)"
        )
    return arr.reshape(-1, per_point)


def _check_count(count: int, path: Path, where: str) -> None:
    if count not in _COUNTS:
        raise DemoFormatError(
            f"{path}: {where}: {count} keypoints per person; supported are 25 (BODY_25, BODY_25B) and 18 (COCO)"
        )


def _person_id(value: object, path: Path, i: int) -> int:
    if isinstance(value, list) and len(value) > 0:
        value = value[0]
    if value is None or value == []:
        return -1
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    raise DemoFormatError(f"{path}: people[{i}].person_id must be an integer or [integer], got {value!r}")


def _labels(count: int, model: str) -> list[str]:
    if model in _MODEL_NAMES and len(_MODEL_NAMES[model]) == count:
        return [f"{k} ({n})" for k, n in enumerate(_MODEL_NAMES[model])]
    if count == len(COCO_NAMES):
        return [f"{k} ({n})" for k, n in enumerate(COCO_NAMES)]
    if count == len(BODY25_NAMES):
        return [f"{k} ({n} in BODY_25 order)" for k, n in enumerate(BODY25_NAMES)]
    return [str(k) for k in range(count)]


def read_people(path: Path) -> list[dict]:
    """The ``people`` objects of one OpenPose keypoints JSON file (2D or 3D), checked to be a list of
    JSON objects; a file that is unreadable or not such a document is refused naming it."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # ValueError: bad UTF-8, bad JSON, 4300+ digits
        raise DemoFormatError(f"{path}: not a readable OpenPose JSON file ({exc})") from None
    people = doc.get("people") if isinstance(doc, dict) else None
    if not isinstance(people, list):
        raise DemoFormatError(f"{path}: field 'people' (a list) is missing; not an OpenPose keypoints file")
    for i, person in enumerate(people):
        if not isinstance(person, dict):
            raise DemoFormatError(f"{path}: people[{i}] is not a JSON object")
    return people


def _read_frame_file(path: Path, model: str) -> list[_Person]:
    out = []
    for i, person in enumerate(read_people(path)):
        pose = _keypoint_array(person.get("pose_keypoints_3d"), path, f"people[{i}].pose_keypoints_3d")
        pose_2d = _keypoint_array(
            person.get("pose_keypoints_2d"), path, f"people[{i}].pose_keypoints_2d", per_point=3
        )
        for arr, name in ((pose, "pose_keypoints_3d"), (pose_2d, "pose_keypoints_2d")):
            if arr is not None:
                _check_count(len(arr), path, f"people[{i}].{name}")
        if pose is not None and pose_2d is not None and len(pose) != len(pose_2d):
            raise DemoFormatError(
                f"{path}: people[{i}] has {len(pose_2d)} keypoints in pose_keypoints_2d but {len(pose)} in pose_keypoints_3d"
            )
        hand = _keypoint_array(
            person.get("hand_right_keypoints_3d"), path, f"people[{i}].hand_right_keypoints_3d"
        )
        if hand is not None and len(hand) != NUM_HAND_KEYPOINTS:
            raise DemoFormatError(
                f"{path}: people[{i}].hand_right_keypoints_3d has {len(hand)} keypoints, expected {NUM_HAND_KEYPOINTS}"
            )
        for arr, field_name, names in (
            (pose, "pose_keypoints_3d", None),
            (hand, "hand_right_keypoints_3d", HAND_NAMES),
        ):
            if arr is not None:
                labels = names if names is not None else _labels(len(arr), model)
                require_finite(arr[None], labels, lambda _f, fn=field_name, i=i: f"{path}: people[{i}].{fn}")
                mark_missing(arr)
        has_2d = pose_2d is not None
        out.append(_Person(_person_id(person.get("person_id"), path, i), pose, hand, has_2d))
    return out


def _frame_indices(files: list[Path], max_gap_frames: int | None) -> tuple[list[int], list[str]]:
    """Frame slot of each file from the number in its name; gaps in the numbering become missing frames.

    Refuses, before anything is allocated, a run of absent numbers longer than ``max_gap_frames``
    (None: no limit) and more than :data:`MAX_INSERTED_FRAMES` absent numbers in all.
    """
    numbers = []
    for f in files:
        match = _FRAME_NUMBER.search(f.name[: -len(_SUFFIX)])
        numbers.append(int(match.group(1)) if match else None)
    if any(n is None for n in numbers):
        return list(range(len(files))), [
            "some file names carry no frame number; frames taken in natural name order"
        ]
    seen: dict[int, Path] = {}
    for n, f in zip(numbers, files, strict=True):
        if n in seen:
            raise DemoFormatError(
                f"{f.parent}: {seen[n].name} and {f.name} carry the same frame number {n}; one folder must hold one recording"
            )
        seen[n] = f
    order = sorted(seen.items())
    first, last = order[0], order[-1]
    gaps = last[0] - first[0] + 1 - len(files)
    if not gaps:
        return [n - first[0] for n in numbers], []
    (before, before_file), (after, after_file) = max(
        itertools.pairwise(order), key=lambda pair: pair[1][0] - pair[0][0]
    )
    run = after - before - 1
    if max_gap_frames is not None and run > max_gap_frames:
        raise DemoFormatError(
            f"{after_file}: frame number {after} follows {before} ({before_file.name}), {run} absent frames, more "
            f"than max_gap_frames {max_gap_frames} can fill; is a file misnamed or from another recording?"
        )
    if gaps > MAX_INSERTED_FRAMES:
        raise DemoFormatError(
            f"{after_file}: the frame numbers {first[0]}..{last[0]} of {len(files)} files leave {gaps} absent frames "
            f"(at most {MAX_INSERTED_FRAMES}); the largest jump is {before} ({before_file.name}) to {after}"
        )
    return [n - first[0] for n in numbers], [
        f"{gaps} frame numbers absent from the folder were inserted as missing frames"
    ]


def _select(
    frames: list[list[_Person]], person: str | int, folder: Path, files: list[Path]
) -> tuple[list, list[str]]:
    """The chosen person's (pose, hand) per frame (None where absent), and notes."""
    if person == "largest":
        chosen, crowded = [], 0
        for people in frames:
            people = [p for p in people if p.pose is not None]
            crowded += len(people) > 1
            chosen.append(people[largest_candidate([p.pose for p in people])] if people else None)
        notes = (
            [f"{crowded} frames held several people; the largest (bounding-box diagonal) was taken"]
            if crowded
            else []
        )
        return chosen, notes
    if isinstance(person, bool) or not isinstance(person, (int, np.integer)):
        raise DemoFormatError(f"person must be 'largest' or an integer person_id, got {person!r}")
    present = sorted({p.person_id for people in frames for p in people})
    if person not in present:
        hint = (
            " (OpenPose writes -1 when it does not track people; use person='largest')"
            if present == [-1]
            else ""
        )
        raise DemoFormatError(
            f"{folder}: person_id {person} does not occur in any of the {len(files)} files; ids present: {present}{hint}"
        )
    chosen = []
    for people in frames:
        matches = [p for p in people if p.person_id == person and p.pose is not None]
        chosen.append(matches[largest_candidate([p.pose for p in matches])] if matches else None)
    absent = sum(c is None for c in chosen)
    notes = [f"person_id {person} selected"] + (
        [f"person_id {person} absent in {absent} frames (missing)"] if absent else []
    )
    return chosen, notes


def _ratio(raw: np.ndarray, c: int, a: int, b: int) -> np.ndarray:
    """|c - (a+b)/2| / |a - b| per frame (NaN when a point is missing)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        mid = (raw[:, a, :3] + raw[:, b, :3]) / 2
        return np.linalg.norm(raw[:, c, :3] - mid, axis=1) / np.linalg.norm(
            raw[:, a, :3] - raw[:, b, :3], axis=1
        )


def _median(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else float("nan")


def detect_25_keypoint_model(raw: np.ndarray, source: str) -> tuple[str, str]:
    """Tell BODY_25 from BODY_25B by geometry; returns (model, note) or refuses when ambiguous.

    BODY_25: Neck (1) at the midpoint of the shoulders (2, 5) and MidHip (8) at that of the hips (9, 12).
    BODY_25B: eyes (1, 2) close together relative to the shoulders (5, 6), UpperNeck (17) near their midpoint.
    """
    r25 = _median(np.fmax(_ratio(raw, 1, 2, 5), _ratio(raw, 8, 9, 12)))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        eyes = np.linalg.norm(raw[:, 1, :3] - raw[:, 2, :3], axis=1) / np.linalg.norm(
            raw[:, 5, :3] - raw[:, 6, :3], axis=1
        )
    r25b = _median(np.fmax(eyes, _ratio(raw, 17, 5, 6)))
    if r25 < 0.25 and not r25b < 0.5:
        return "BODY_25", f"model detected as BODY_25 by geometry (Neck/MidHip midpoint residual {r25:.3f})"
    if r25b < 0.5 and not r25 < 0.25:
        return "BODY_25B", f"model detected as BODY_25B by geometry (eye/upper-neck residual {r25b:.3f})"
    raise DemoFormatError(
        f"{source}: 25 keypoints per person, but the geometry tells neither BODY_25 (residual {r25:.3f}, "
        f"expected < 0.25) nor BODY_25B (residual {r25b:.3f}, expected < 0.5); pass model='BODY_25' or model='BODY_25B'"
    )


def _normalise_model(model: str) -> str:
    key = str(model).upper().replace("-", "_")
    key = {"BODY25": "BODY_25", "BODY25B": "BODY_25B"}.get(key, key)
    if key != "AUTO" and key not in OPENPOSE_MODELS:
        raise DemoFormatError(
            f"unknown OpenPose model {model!r}; expected 'auto' or one of {', '.join(OPENPOSE_MODELS)}"
        )
    return key.lower() if key == "AUTO" else key


def _mapped(raw: np.ndarray, model: str) -> tuple[np.ndarray, list[str]]:
    """The keypoints of ``model`` in BODY25 slots (Neck, MidHip derived where the model has none)."""
    if model == "BODY_25":
        return raw, []
    kp = remap(raw, _mapping_to_body25(_MODEL_NAMES[model]))
    if model == "BODY_25B":
        notes = [
            "BODY_25B mapped to BODY25 by name; UpperNeck and HeadTop dropped",
            derive_midpoint(kp, "Neck", "RShoulder", "LShoulder"),
        ]
    else:
        notes = ["COCO mapped to BODY25 by name; feet (toes, heels) missing"]
    notes.append(derive_midpoint(kp, "MidHip", "RHip", "LHip"))
    return kp, notes


def _to_body25(raw: np.ndarray, model: str, source: str) -> tuple[np.ndarray, list[str]]:
    """Map the raw keypoints by the given or detected model, and refuse a model the shape does not fit."""
    count = raw.shape[1]
    expected = {name: len(names) for name, names in _MODEL_NAMES.items()}
    if count not in expected.values():
        raise DemoFormatError(
            f"{source}: {count} keypoints per person; supported are 25 (BODY_25, BODY_25B) and 18 (COCO)"
        )
    if model != "auto" and expected[model] != count:
        raise DemoFormatError(
            f"{source}: model={model!r} has {expected[model]} keypoints but the files hold {count}"
        )
    notes = []
    how = "given"
    if model == "auto":
        how = "detected"
        if count == len(COCO_NAMES):
            model = "COCO"
            notes.append("model detected as COCO (18 keypoints)")
        else:
            model, note = detect_25_keypoint_model(raw, source)
            notes.append(note)
    else:
        notes.append(f"model {model} (given)")
    kp, map_notes = _mapped(raw, model)
    faults = shape_faults(kp)
    if faults:
        same_count = [m for m, n in expected.items() if n == count and m != model]
        fitting = [m for m in same_count if not shape_faults(_mapped(raw, m)[0])]
        if fitting:
            raise DemoFormatError(
                f"{source}: the keypoints do not form a human skeleton as {model} ({how}): {'; '.join(faults)}; "
                f"they do as {fitting[0]}: pass model='{fitting[0]}'"
                + (" or 'auto'" if how == "given" else "")
            )
        others = f", nor as {' or '.join(same_count)}" if same_count else ""
        raise DemoFormatError(
            f"{source}: the keypoints do not form a human skeleton as {model} ({how}): {'; '.join(faults)}{others}"
        )
    notes += map_notes
    notes.append(
        f"skeleton shape fits {model} (limbs alike left and right and in proportion, Neck and MidHip centred, "
        f"hips below the shoulders)"
    )
    return kp, notes


def to_body25(raw: np.ndarray, model: str, source: str) -> tuple[np.ndarray, str, list[str]]:
    """(T, K, 4) keypoints of ``model`` ('auto': detected) in BODY25 order, the model and notes.

    Refuses keypoints whose mapped skeleton is not human-shaped (used for triangulated 2D views)."""
    model = _normalise_model(model)
    detected = None
    if model == "auto":
        model, detected = (
            ("COCO", "model detected as COCO (18 keypoints)")
            if raw.shape[1] == len(COCO_NAMES)
            else detect_25_keypoint_model(raw, source)
        )
    kp, notes = _to_body25(raw, model, source)
    return kp, model, ([detected] + notes[1:]) if detected else notes


def model_keypoint_names(model: str) -> tuple[str, ...]:
    """Keypoint names of an OpenPose model in its own order."""
    return _MODEL_NAMES[_normalise_model(model)]


def read_openpose_folder(
    folder: str | Path,
    *,
    person: str | int = "largest",
    model: str = "auto",
    units: str = "auto",
    up: str = "auto",
    fps: float | None = None,
    max_gap_frames: int | None = None,
) -> Body25Sequence:
    """Read a folder of OpenPose ``*_keypoints.json`` files holding 3D keypoints (``--3d``).

    Frames follow the number in the file names; an empty ``people`` list is a frame with nobody.
    Absent frame numbers become missing frames; a run of more than ``max_gap_frames`` of them (None:
    no limit but :data:`MAX_INSERTED_FRAMES` in all) is refused before anything is read.
    ``person``: 'largest' or a person_id. ``model``: 'auto', 'BODY_25', 'BODY_25B' or 'COCO'.
    ``units``/``up``: 'auto' (guessed, noted) or given. ``fps``: the files carry none; when not
    given, the frame rate ``xekbc triangulate`` wrote beside them (:data:`TRIANGULATION_REPORT`),
    else :data:`DEFAULT_FPS`.
    """
    folder = Path(folder)
    model = _normalise_model(model)
    if not folder.is_dir():
        raise DemoFormatError(f"{folder}: not a folder of OpenPose *{_SUFFIX} files")
    files = keypoint_files(folder)
    if not files:
        raise DemoFormatError(f"{folder}: no *{_SUFFIX} files in this folder")
    if max_gap_frames is not None and (
        isinstance(max_gap_frames, bool) or not isinstance(max_gap_frames, int) or max_gap_frames < 0
    ):
        raise DemoFormatError(
            f"max_gap_frames must be a non-negative integer or None, got {max_gap_frames!r}"
        )
    slots, notes = _frame_indices(files, max_gap_frames)
    parsed = [_read_frame_file(f, model) for f in files]
    if not any(p.pose is not None for people in parsed for p in people):
        if not any(parsed):
            raise DemoFormatError(
                f"{folder}: nobody was detected in any of the {len(files)} files (all 'people' lists empty)"
            )
        only_2d = (
            "only 2D keypoints (pose_keypoints_2d)"
            if any(p.has_2d for ps in parsed for p in ps)
            else "no keypoints"
        )
        raise DemoFormatError(
            f"{folder}: the files hold {only_2d}; 3D keypoints (pose_keypoints_3d, from OpenPose's 3D "
            f"reconstruction --3d) are required; 2D folders of two or more calibrated cameras become one with "
            f"xekbc triangulate CAMDIR CAMDIR --calibration FILE --out DIR"
        )
    chosen, select_notes = _select(parsed, person, folder, files)
    notes += select_notes
    counts = {len(c.pose): f for c, f in zip(chosen, files, strict=True) if c is not None}
    if not counts:
        raise DemoFormatError(
            f"{folder}: person_id {person} has no 3D keypoints (pose_keypoints_3d) in any file"
        )
    if len(counts) > 1:
        detail = ", ".join(f"{n} in {f.name}" for n, f in counts.items())
        raise DemoFormatError(
            f"{folder}: the number of keypoints per person changes between files ({detail})"
        )
    count = next(iter(counts))
    frames = max(slots) + 1
    raw = missing_points(frames, count)
    hand = missing_points(frames, NUM_HAND_KEYPOINTS)
    has_hand = False
    for slot, c in zip(slots, chosen, strict=True):
        if c is not None:
            raw[slot] = c.pose
            if c.hand is not None:
                hand[slot] = c.hand
                has_hand = True
    kp, model_notes = _to_body25(raw, model, str(folder))
    notes += model_notes
    notes.append(f"{len(files)} frame files, {files[0].name} .. {files[-1].name}")
    fps, fps_note = _folder_fps(folder, fps)
    notes.append(fps_note)
    options = {"person": person, "model": model, "units": units, "up": up, "fps": fps}
    return build_sequence(
        kp,
        fps=fps,
        units=units,
        up=up,
        fmt="openpose",
        files=[str(folder)],
        options=options,
        notes=notes,
        hand_right=hand if has_hand else None,
        units_from="given",
    )


def _folder_fps(folder: Path, fps: float | None) -> tuple[float, str]:
    """The frame rate to use and where it came from: the option, the triangulation report, or the default."""
    if fps is not None:
        return float(fps), f"fps {float(fps):g} from the fps option (OpenPose files carry no frame rate)"
    report = folder / TRIANGULATION_REPORT
    if report.is_file():
        try:
            value = json.loads(report.read_text(encoding="utf-8")).get("fps")
        except (OSError, ValueError, AttributeError):
            value = None
        if isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value < 10_000:
            return float(value), f"fps {float(value):g} from {TRIANGULATION_REPORT} (the cameras' frame rate)"
    return DEFAULT_FPS, (
        f"fps {DEFAULT_FPS:g}, the default: OpenPose files carry no frame rate; give the capture's with --fps"
    )


def write_openpose_folder(
    seq: Body25Sequence,
    folder: str | Path,
    prefix: str = "demo",
    units: str = "mm",
    up: str = "z",
    decimals: int | None = None,
) -> list[Path]:
    """Write ``seq`` as an OpenPose BODY_25 3D folder (``<prefix>_<frame:012d>_keypoints.json``).

    Missing keypoints are written as 0, 0, 0, 0 and frames without any keypoint as an empty
    ``people`` list, as OpenPose does. ``up`` names the file axis that receives world Z.
    ``decimals`` rounds the written numbers (None keeps full precision).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / f"{prefix}_{i:012d}{_SUFFIX}" for i in range(seq.num_frames)]
    stale = {p.name for p in folder.glob(f"*{_SUFFIX}")} - {p.name for p in paths}
    if stale:
        raise DemoFormatError(
            f"{folder}: already holds other keypoint files (e.g. {sorted(stale)[0]}); write into an empty folder"
        )
    file_from_world = up_rotation(up) / unit_scale(units)  # row vectors: p_file = p_world @ R / scale

    def file_points(points: np.ndarray) -> np.ndarray:
        out = points.copy()
        out[..., :3] = points[..., :3] @ file_from_world
        out[out[..., 3] == 0] = 0.0
        return out if decimals is None else np.round(out, decimals)

    body = file_points(seq.keypoints)
    hand = None if seq.hand_right is None else file_points(seq.hand_right)
    for i, path in enumerate(paths):
        people = []
        if (body[i, :, 3] > 0).any() or (hand is not None and (hand[i, :, 3] > 0).any()):
            people.append(
                {
                    "person_id": [-1],
                    "pose_keypoints_2d": [],
                    "face_keypoints_2d": [],
                    "hand_left_keypoints_2d": [],
                    "hand_right_keypoints_2d": [],
                    "pose_keypoints_3d": body[i].ravel().tolist(),
                    "face_keypoints_3d": [],
                    "hand_left_keypoints_3d": [],
                    "hand_right_keypoints_3d": [] if hand is None else hand[i].ravel().tolist(),
                }
            )
        path.write_text(json.dumps({"version": 1.3, "people": people}), encoding="utf-8")
    return paths
