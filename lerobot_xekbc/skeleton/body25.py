"""The BODY25 skeleton, the sequence every demonstration reader returns, and the torso frame.

World convention of a :class:`Body25Sequence`: metres, right-handed, Z up. A missing keypoint has
confidence 0 and x, y, z = NaN, never a position at the origin. The helpers at the end of this
module bring reader output into that convention (units, up axis, derived keypoints).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from lerobot_xekbc.errors import DemoFormatError

BODY25_NAMES: tuple[str, ...] = (
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "MidHip",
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
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
)
NUM_KEYPOINTS = len(BODY25_NAMES)

Keypoint = IntEnum("Keypoint", [(name, i) for i, name in enumerate(BODY25_NAMES)])
Keypoint.__doc__ = "BODY25 keypoint indices in OpenPose order (Keypoint.RWrist == 4)."

HAND_NAMES: tuple[str, ...] = (
    "Wrist",
    "ThumbCMC",
    "ThumbMCP",
    "ThumbIP",
    "ThumbTip",
    "IndexMCP",
    "IndexPIP",
    "IndexDIP",
    "IndexTip",
    "MiddleMCP",
    "MiddlePIP",
    "MiddleDIP",
    "MiddleTip",
    "RingMCP",
    "RingPIP",
    "RingDIP",
    "RingTip",
    "PinkyMCP",
    "PinkyPIP",
    "PinkyDIP",
    "PinkyTip",
)
NUM_HAND_KEYPOINTS = len(HAND_NAMES)

TORSO_KEYPOINTS: tuple[str, ...] = ("RShoulder", "LShoulder", "Neck", "MidHip")
"""Keypoints the torso frame is built from."""

SOURCE_KEYPOINTS: tuple[str, ...] = ("RShoulder", "RElbow", "RWrist", "LShoulder")
"""Keypoints a source file must name for the right arm and the torso frame (MidHip and Neck can be
derived from the hips and the shoulders)."""


def lacking_source_keypoints(have: set[str]) -> list[str]:
    """What a file naming the keypoints ``have`` lacks for the right arm and the torso frame."""
    lacking = [name for name in SOURCE_KEYPOINTS if name not in have]
    if "MidHip" not in have and not {"RHip", "LHip"} <= have:
        lacking.append("MidHip (or RHip and LHip)")
    return lacking


_BODY_LOOKUP = {name.lower(): i for i, name in enumerate(BODY25_NAMES)}
_HAND_LOOKUP = {name.lower(): i for i, name in enumerate(HAND_NAMES)}


def _lookup(name_or_index: str | int, names: tuple[str, ...], lookup: dict[str, int], what: str) -> int:
    if isinstance(name_or_index, (int, np.integer)) and not isinstance(name_or_index, bool):
        if 0 <= int(name_or_index) < len(names):
            return int(name_or_index)
        raise DemoFormatError(f"{what} index {name_or_index} is out of range 0..{len(names) - 1}")
    if isinstance(name_or_index, str) and name_or_index.lower() in lookup:
        return lookup[name_or_index.lower()]
    raise DemoFormatError(f"unknown {what} {name_or_index!r}; expected one of {', '.join(names)}")


def index(name_or_index: str | int) -> int:
    """BODY25 index of a keypoint given by name (case-insensitive), Keypoint member or index."""
    return _lookup(name_or_index, BODY25_NAMES, _BODY_LOOKUP, "BODY25 keypoint")


def hand_index(name_or_index: str | int) -> int:
    """OpenPose hand index (0 wrist .. 20 pinky tip) of a hand keypoint name or index."""
    return _lookup(name_or_index, HAND_NAMES, _HAND_LOOKUP, "hand keypoint")


@dataclass(frozen=True)
class Provenance:
    """Where a sequence came from: format, source paths, reader options and what was derived."""

    format: str
    files: tuple[str, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "files", tuple(str(f) for f in self.files))
        object.__setattr__(self, "options", dict(self.options))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    def with_notes(self, *notes: str) -> Provenance:
        """A copy with extra notes appended."""
        return dataclasses.replace(self, notes=self.notes + tuple(notes))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form, e.g. for dataset metadata."""
        return {
            "format": self.format,
            "files": list(self.files),
            "options": _json_ready(self.options),
            "notes": list(self.notes),
        }


def _json_ready(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (str, int, float, bool, type(None))):
        return value
    return value.item() if isinstance(value, np.generic) else repr(value)


_KEEP: Any = object()


def _validated_points(array: Any, count: int, what: str, frames: int | None) -> np.ndarray:
    arr = np.asarray(array)
    if arr.dtype.kind not in "biuf":
        raise DemoFormatError(f"{what} must be a numeric array, got dtype {arr.dtype}")
    if arr.ndim != 3 or arr.shape[1:] != (count, 4):
        raise DemoFormatError(
            f"{what} must have shape (T, {count}, 4) = x, y, z, confidence; got {arr.shape}"
        )
    if frames is not None and arr.shape[0] != frames:
        raise DemoFormatError(f"{what} has {arr.shape[0]} frames but the body has {frames}")
    arr = np.array(arr, dtype=np.float64)
    require_finite(
        arr, HAND_NAMES if count == NUM_HAND_KEYPOINTS else BODY25_NAMES, lambda f: f"{what}, frame {f}"
    )
    mark_missing(arr)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Body25Sequence:
    """T frames of BODY25 keypoints (x, y, z, confidence) in metres, Z-up world, at ``fps``.

    ``hand_right`` holds the 21 OpenPose right-hand keypoints in the same convention, or None.
    Arrays are stored as read-only float64 copies; missing points are NaN with confidence 0.
    """

    keypoints: np.ndarray
    fps: float
    hand_right: np.ndarray | None = None
    source: Provenance = field(default_factory=lambda: Provenance(format="array"))

    def __post_init__(self) -> None:
        kp = _validated_points(self.keypoints, NUM_KEYPOINTS, "keypoints", None)
        if kp.shape[0] < 1:
            raise DemoFormatError("a Body25Sequence needs at least one frame")
        object.__setattr__(self, "keypoints", kp)
        if self.hand_right is not None:
            object.__setattr__(
                self,
                "hand_right",
                _validated_points(self.hand_right, NUM_HAND_KEYPOINTS, "hand_right", kp.shape[0]),
            )
        try:
            fps = float(self.fps)
        except (TypeError, ValueError):
            raise DemoFormatError(f"fps must be a number, got {self.fps!r}") from None
        if not np.isfinite(fps) or fps <= 0:
            raise DemoFormatError(f"fps must be a positive finite number, got {self.fps!r}")
        object.__setattr__(self, "fps", fps)
        if not isinstance(self.source, Provenance):
            raise DemoFormatError(f"source must be a Provenance, got {type(self.source).__name__}")

    @property
    def num_frames(self) -> int:
        """Number of frames T."""
        return int(self.keypoints.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, starting at 0."""
        return np.arange(self.num_frames) / self.fps

    def positions(self, name_or_index: str | int) -> np.ndarray:
        """(T, 3) positions of one keypoint in metres (NaN where missing)."""
        return self.keypoints[:, index(name_or_index), :3]

    def confidence(self, name_or_index: str | int) -> np.ndarray:
        """(T,) confidence of one keypoint (0 where missing)."""
        return self.keypoints[:, index(name_or_index), 3]

    def missing_mask(self) -> np.ndarray:
        """(T, 25) True where a keypoint is missing."""
        return self.keypoints[:, :, 3] <= 0

    def with_keypoints(
        self, keypoints: np.ndarray, note: str | None = None, *, hand_right: np.ndarray | None = _KEEP
    ) -> Body25Sequence:
        """A copy with new keypoints (and optionally new hand keypoints) and an extra provenance note."""
        source = self.source.with_notes(note) if note else self.source
        hand = self.hand_right if hand_right is _KEEP else hand_right
        return Body25Sequence(keypoints=keypoints, fps=self.fps, hand_right=hand, source=source)

    def slice(self, start: int | None, stop: int | None) -> Body25Sequence:
        """Frames start..stop-1 (Python slice semantics) as a new sequence."""
        frames = range(self.num_frames)[slice(start, stop)]
        if len(frames) == 0:
            raise DemoFormatError(f"slice({start}, {stop}) of a {self.num_frames}-frame sequence is empty")
        sel = slice(frames.start, frames.stop)
        hand = None if self.hand_right is None else self.hand_right[sel]
        note = f"frames {frames.start}..{frames.stop - 1} of {self.num_frames} kept"
        return self.with_keypoints(self.keypoints[sel], note=note, hand_right=hand)


# --- torso frame -------------------------------------------------------------------------------


def torso_frames(seq: Body25Sequence) -> np.ndarray:
    """(T, 4, 4) world-from-torso transforms: origin RShoulder, x forward, y left, z up.

    y points from RShoulder to LShoulder, z from MidHip to Neck orthogonalised against y, x = y × z.
    Frames where one of those keypoints is missing (or the axes degenerate) are all NaN.
    """
    kp = seq.keypoints
    r_sh, l_sh = kp[:, Keypoint.RShoulder, :3], kp[:, Keypoint.LShoulder, :3]
    neck, mid_hip = kp[:, Keypoint.Neck, :3], kp[:, Keypoint.MidHip, :3]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        y = l_sh - r_sh
        y_len = np.linalg.norm(y, axis=1, keepdims=True)
        y = y / y_len
        up = neck - mid_hip
        z = up - np.sum(up * y, axis=1, keepdims=True) * y
        z_len = np.linalg.norm(z, axis=1, keepdims=True)
        z = z / z_len
    x = np.cross(y, z)
    frames = np.zeros((seq.num_frames, 4, 4))
    frames[:, :3, 0], frames[:, :3, 1], frames[:, :3, 2], frames[:, :3, 3] = x, y, z, r_sh
    frames[:, 3, 3] = 1.0
    bad = ~np.isfinite(frames).all(axis=(1, 2)) | (y_len[:, 0] < 1e-9) | (z_len[:, 0] < 1e-9)
    frames[bad] = np.nan
    return frames


def points_in_torso_frame(frames: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Express (T, K, 3) world points in the torso frames (T, 4, 4) returned by :func:`torso_frames`."""
    rot, origin = frames[:, :3, :3], frames[:, :3, 3]
    return np.einsum("tji,tkj->tki", rot, points - origin[:, None, :])


def to_torso_frame(seq: Body25Sequence) -> np.ndarray:
    """(T, 25, 3) body keypoints in the torso frame (NaN where the point or the frame is missing)."""
    return points_in_torso_frame(torso_frames(seq), seq.keypoints[:, :, :3])


def hand_to_torso_frame(seq: Body25Sequence) -> np.ndarray:
    """(T, 21, 3) right-hand keypoints in the torso frame; the sequence must carry hand keypoints."""
    if seq.hand_right is None:
        raise DemoFormatError(
            f"the sequence from {', '.join(seq.source.files) or seq.source.format} has no hand keypoints"
        )
    return points_in_torso_frame(torso_frames(seq), seq.hand_right[:, :, :3])


# --- bringing reader output into the world convention ------------------------------------------

UNIT_SCALES: Mapping[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
"""Metres per file unit."""


_R = {
    "z": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "-z": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),
    "y": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "-y": ((0, 0, 1), (-1, 0, 0), (0, -1, 0)),
    "x": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    "-x": ((0, 1, 0), (0, 0, -1), (-1, 0, 0)),
}
UP_AXES: tuple[str, ...] = tuple(_R)
"""Up axes a file may use; each maps to Z-up by a fixed rotation (see :func:`up_rotation`)."""


def up_rotation(up: str) -> np.ndarray:
    """3x3 rotation world-from-file for a file whose up axis is ``up``.

    z: identity; -z: (x, -y, -z); y (OpenSim: x forward, y up, z right): (x, -z, y);
    -y (camera: x right, y down, z forward): (z, -x, -y); x: (y, z, x); -x: (y, -z, -x).
    """
    key = up.strip().lower().lstrip("+") if isinstance(up, str) else up
    if key not in _R:
        raise DemoFormatError(f"unknown up axis {up!r}; expected 'auto' or one of {', '.join(UP_AXES)}")
    return np.array(_R[key], dtype=np.float64)


_UNIT_ALIASES = {
    "metre": "m",
    "meter": "m",
    "metres": "m",
    "meters": "m",
    "centimetre": "cm",
    "centimeter": "cm",
    "centimetres": "cm",
    "centimeters": "cm",
    "millimetre": "mm",
    "millimeter": "mm",
    "millimetres": "mm",
    "millimeters": "mm",
    "in": "inch",
    "inches": "inch",
}


def normalise_units(units: str) -> str:
    """Canonical unit name ('m', 'cm', 'mm', 'inch' or 'auto') of a case-insensitive unit spelling."""
    key = units.strip().lower() if isinstance(units, str) else units
    key = _UNIT_ALIASES.get(key, key)
    if key != "auto" and key not in UNIT_SCALES:
        raise DemoFormatError(f"unknown units {units!r}; expected 'auto' or one of {', '.join(UNIT_SCALES)}")
    return key


def unit_scale(units: str) -> float:
    """Metres per unit for 'm', 'cm', 'mm' or 'inch' (any case; 'millimetres' etc. accepted)."""
    key = normalise_units(units)
    if key == "auto":
        raise DemoFormatError("units 'auto' must be resolved before scaling")
    return UNIT_SCALES[key]


def _valid(kp: np.ndarray, name: str) -> np.ndarray:
    return kp[:, Keypoint[name], 3] > 0


def guess_units(keypoints: np.ndarray, source: str) -> tuple[str, str]:
    """The file's length unit from the skeleton's segment lengths; returns (units, note)."""
    from lerobot_xekbc.skeleton.plausibility import decide_units

    return decide_units(keypoints, source)


def detect_up_axis(keypoints: np.ndarray, source: str) -> tuple[str, str]:
    """Pick the file axis neck − mid-hip points along most consistently; returns (axis, note)."""
    both = _valid(keypoints, "Neck") & _valid(keypoints, "MidHip")
    with np.errstate(over="ignore", invalid="ignore"):
        vec = keypoints[both, Keypoint.Neck, :3] - keypoints[both, Keypoint.MidHip, :3]
        norm = np.linalg.norm(vec, axis=1)
    usable = np.isfinite(norm) & (norm > 0)
    vec = vec[usable] / norm[usable, None]
    if len(vec) == 0:
        raise DemoFormatError(
            f"{source}: cannot detect the up axis, no frame has both Neck and MidHip; pass up='y' or similar"
        )
    mean = vec.mean(axis=0)
    axis = int(np.argmax(np.abs(mean)))
    alignment = float(abs(mean[axis]))
    if not alignment >= 0.7:
        raise DemoFormatError(
            f"{source}: cannot detect the up axis, the neck-minus-mid-hip direction has no dominant axis "
            f"(mean direction {np.round(mean, 3).tolist()}); pass up='y', up='z', up='-y' or similar"
        )
    name = ("-" if mean[axis] < 0 else "") + "xyz"[axis]
    note = f"up axis detected as {name} (mean neck-minus-mid-hip alignment {alignment:.3f} over {len(vec)} frames), rotated to Z-up"
    return name, note


def require_finite(points: np.ndarray, names: Sequence[str], where: Callable[[int], str]) -> None:
    """Refuse NaN/inf coordinates with non-zero confidence, and non-finite or negative confidences.

    ``where(frame)`` names the file and frame in the message.
    """
    conf = points[..., 3]
    bad = ~np.isfinite(conf) | (conf < 0) | ((conf != 0) & ~np.isfinite(points[..., :3]).all(axis=-1))
    if bad.any():
        frame, k = (int(i) for i in np.argwhere(bad)[0])
        values = ", ".join(f"{v:g}" for v in points[frame, k])
        raise DemoFormatError(
            f"{where(frame)}: keypoint {names[k]} has x, y, z, confidence = {values} "
            f"(non-finite coordinates are only allowed with confidence 0, confidences must be finite and >= 0)"
        )


def mark_missing(points: np.ndarray) -> np.ndarray:
    """In place: confidence-0 points get NaN coordinates; returns the array."""
    points[points[..., 3] == 0, :3] = np.nan
    return points


def missing_points(frames: int, count: int = NUM_KEYPOINTS) -> np.ndarray:
    """(frames, count, 4) array of missing points (NaN coordinates, confidence 0)."""
    out = np.full((frames, count, 4), np.nan)
    out[..., 3] = 0.0
    return out


def remap(points: np.ndarray, mapping: Mapping[int, int], count: int = NUM_KEYPOINTS) -> np.ndarray:
    """(T, count, 4) array with out[:, target] = points[:, source] for each target: source pair."""
    out = missing_points(points.shape[0], count)
    if mapping:
        targets, sources = zip(*mapping.items(), strict=True)
        out[:, list(targets)] = points[:, list(sources)]
    return out


def derive_midpoint(keypoints: np.ndarray, target: str, a: str, b: str) -> str:
    """In place: keypoint ``target`` = mean of ``a`` and ``b`` (confidence = the lower one); returns the note."""
    ia, ib = Keypoint[a], Keypoint[b]
    with np.errstate(over="ignore", invalid="ignore"):
        keypoints[:, Keypoint[target], :3] = keypoints[:, ia, :3] / 2 + keypoints[:, ib, :3] / 2
    keypoints[:, Keypoint[target], 3] = np.minimum(keypoints[:, ia, 3], keypoints[:, ib, 3])
    mark_missing(keypoints[:, Keypoint[target]])
    return f"{target} derived as the mean of {a} and {b}"


def largest_candidate(candidates: Sequence[np.ndarray]) -> int:
    """Index of the (K, 4) candidate whose valid points span the largest bounding-box diagonal."""
    best, best_size = 0, -1.0
    for i, pts in enumerate(candidates):
        valid = pts[(pts[:, 3] > 0) & np.isfinite(pts[:, :3]).all(axis=1), :3]
        with np.errstate(over="ignore", invalid="ignore"):
            size = float(np.linalg.norm(valid.max(axis=0) - valid.min(axis=0))) if len(valid) else -1.0
        if size > best_size:
            best, best_size = i, size
    return best


MAX_COORDINATE_M = 10_000.0
"""Largest accepted |x|, |y| or |z| of an observed keypoint, in metres: farther is a corrupt value."""

FRAME_RATE_RANGE = (0.1, 100_000.0)
"""Frame rates (Hz) a reader accepts; outside it, resampling or timing would be meaningless or huge."""


def build_sequence(
    keypoints: np.ndarray,
    *,
    fps: float,
    units: str,
    up: str,
    fmt: str,
    files: Iterable[str],
    options: Mapping[str, Any],
    notes: Iterable[str] = (),
    hand_right: np.ndarray | None = None,
    scale: float = 1.0,
    units_from: str = "given",
) -> Body25Sequence:
    """Convert reader output (file units, file axes) to metres and Z-up, and wrap it with provenance.

    ``units`` and ``up`` may be 'auto' (guessed from shoulder width / neck-minus-mid-hip, noted);
    ``scale`` multiplies lengths after the unit conversion; ``units_from`` says where given units
    came from. The result's segment lengths are checked against the human range
    (:mod:`lerobot_xekbc.skeleton.plausibility`): a skeleton that is not human-sized in these units
    is refused, frames outside the range are noted.
    """
    from lerobot_xekbc.skeleton.plausibility import check_segment_lengths

    notes = list(notes)
    files = [str(f) for f in files]
    source = ", ".join(files) or fmt
    try:
        rate = float(fps)
    except (TypeError, ValueError):
        raise DemoFormatError(f"{source}: fps must be a number, got {fps!r}") from None
    if not FRAME_RATE_RANGE[0] <= rate <= FRAME_RATE_RANGE[1]:
        raise DemoFormatError(
            f"{source}: frame rate {fps!r} Hz is outside {FRAME_RATE_RANGE[0]:g}-{FRAME_RATE_RANGE[1]:g} Hz; pass fps="
        )
    units = normalise_units(units)
    up = up.strip().lower() if isinstance(up, str) else up
    how = units_from
    if units == "auto":
        units, how = guess_units(keypoints, source)
        notes.append(how)
    try:
        factor = unit_scale(units) * float(scale)
    except (TypeError, ValueError):
        raise DemoFormatError(f"{source}: scale must be a number, got {scale!r}") from None
    if not np.isfinite(factor) or factor <= 0:
        raise DemoFormatError(f"{source}: scale must be a positive finite number, got {scale!r}")
    if float(scale) != 1.0:
        how += f", scale {float(scale):g}"
    if up == "auto":
        up, note = detect_up_axis(keypoints, source)
        notes.append(note)
    rot = up_rotation(up) * factor

    def convert(points: np.ndarray, names: Sequence[str]) -> np.ndarray:
        out = points.copy()
        with np.errstate(over="ignore", invalid="ignore"):
            out[..., :3] = points[..., :3] @ rot.T
        require_finite(out, names, lambda f: f"{source}: frame {f}, in metres")
        far = (out[..., 3] > 0) & (np.abs(out[..., :3]) > MAX_COORDINATE_M).any(axis=-1)
        if far.any():
            frame, k = (int(i) for i in np.argwhere(far)[0])
            raise DemoFormatError(
                f"{source}: frame {frame}: keypoint {names[k]} at {', '.join(f'{v:.3g}' for v in out[frame, k, :3])} m, "
                f"farther than {MAX_COORDINATE_M:g} m from the origin (in file units "
                f"{', '.join(f'{v:.3g}' for v in points[frame, k, :3])}); a corrupt value?"
            )
        return out

    body = convert(keypoints, BODY25_NAMES)
    hand = None if hand_right is None else convert(hand_right, HAND_NAMES)
    notes += check_segment_lengths(body, source, units, how)
    provenance = Provenance(format=fmt, files=files, options=options, notes=notes)
    return Body25Sequence(keypoints=body, fps=rate, hand_right=hand, source=provenance)
