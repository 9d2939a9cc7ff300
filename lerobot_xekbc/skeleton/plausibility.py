"""Is a skeleton human-sized and human-shaped? Checks run by the readers on what they read.

Two checks, both on BODY25 arrays (T, 25, 4):

- :func:`check_segment_lengths` (metres, after unit conversion): the median upper-arm, forearm and
  shoulder-width lengths must lie in :data:`HUMAN_RANGE_M`; when they do not, the error says which
  units would make them human. Frames whose lengths leave the range are reported in a provenance
  note starting with :data:`OUT_OF_RANGE_NOTE`.
- :func:`shape_faults` (any unit, any orientation): left and right limbs alike, proportions to
  the shoulder width, Neck between the shoulders, MidHip between the hips, hips below the shoulders.
  Used to tell a right keypoint model from a wrong one.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, UNIT_SCALES, Keypoint

SEGMENTS: Mapping[str, tuple[str, str]] = {
    "right upper arm": ("RShoulder", "RElbow"),
    "right forearm": ("RElbow", "RWrist"),
    "left upper arm": ("LShoulder", "LElbow"),
    "left forearm": ("LElbow", "LWrist"),
    "shoulder width": ("RShoulder", "LShoulder"),
}
"""Segments whose lengths are checked, as (from, to) keypoints."""

HUMAN_RANGE_M: Mapping[str, tuple[float, float]] = {
    "upper arm": (0.10, 0.60),
    "forearm": (0.10, 0.60),
    "shoulder width": (0.12, 0.70),
}
"""Accepted median lengths (m) per kind of segment: an adult's upper arm is about 0.3 m, forearm
0.25 m, shoulder width 0.35 m; the lower ends leave room for children."""

TYPICAL_M: Mapping[str, float] = {"upper arm": 0.30, "forearm": 0.25, "shoulder width": 0.35}
"""An adult's lengths (m), to choose between units that all make a skeleton human-sized."""

DECIDABLE_UNITS = ("m", "cm", "mm", "inch")
"""Units a file that states none may be in (the BVH, TRC and OpenPose writers' choices)."""

OUT_OF_RANGE_NOTE = "segment lengths outside the human range"
"""Start of the provenance note listing frames whose segment lengths leave :data:`HUMAN_RANGE_M`."""

UNCHECKED_NOTE = "segment lengths not checked"
"""Start of the provenance note naming segments whose keypoints are never observed together."""


def _kind(segment: str) -> str:
    return segment.removeprefix("right ").removeprefix("left ")


def human_range(segment: str) -> tuple[float, float]:
    """Accepted length range (m) of one of :data:`SEGMENTS`."""
    return HUMAN_RANGE_M[_kind(segment)]


def segment_lengths(keypoints: np.ndarray) -> dict[str, np.ndarray]:
    """(T,) length of each segment per frame; NaN where an end is missing."""
    kp = np.asarray(keypoints, dtype=np.float64)
    out = {}
    with np.errstate(invalid="ignore", over="ignore"):
        for name, (a, b) in SEGMENTS.items():
            ia, ib = Keypoint[a], Keypoint[b]
            length = np.linalg.norm(kp[:, ia, :3] - kp[:, ib, :3], axis=1)
            length[(kp[:, ia, 3] <= 0) | (kp[:, ib, 3] <= 0) | np.isnan(length)] = (
                np.nan
            )  # inf (overflow) stays
            out[name] = length
    return out


def median_lengths(keypoints: np.ndarray) -> dict[str, float]:
    """Median length of each segment observed in at least one frame."""
    return {
        name: float(np.nanmedian(v))
        for name, v in segment_lengths(keypoints).items()
        if not np.isnan(v).all()
    }


def _in_range(lengths: Mapping[str, float]) -> bool:
    return all(human_range(n)[0] <= v <= human_range(n)[1] for n, v in lengths.items())


def _listing(lengths: Mapping[str, float]) -> str:
    return ", ".join(f"{n} {v:.3g} m" for n, v in lengths.items())


def _ranges() -> str:
    return ", ".join(f"{kind} {low:g}-{high:g} m" for kind, (low, high) in HUMAN_RANGE_M.items())


def decide_units(keypoints: np.ndarray, source: str) -> tuple[str, str]:
    """The length unit of a file that states none, from the skeleton's own median segment lengths
    (file units): the unit of :data:`DECIDABLE_UNITS` in which they are human-sized, the one
    nearest an adult's lengths (in log ratio) when several are; returns (units, note)."""
    medians = median_lengths(keypoints)
    if not medians:
        raise DemoFormatError(
            f"{source}: cannot decide the units, no frame shows both ends of an upper arm, forearm or "
            f"the shoulders; pass units='cm' or similar"
        )
    fitting = {}
    for units in DECIDABLE_UNITS:
        scaled = {n: v * UNIT_SCALES[units] for n, v in medians.items()}
        if _in_range(scaled):
            fitting[units] = sum(np.log(v / TYPICAL_M[_kind(n)]) ** 2 for n, v in scaled.items())
    listing = ", ".join(f"{n} {v:.4g}" for n, v in medians.items())
    if not fitting:
        raise DemoFormatError(
            f"{source}: median segment lengths {listing} (file units) are human-sized in none of "
            f"{', '.join(DECIDABLE_UNITS)} (expected {_ranges()}); pass units= and scale= explicitly"
        )
    units = min(fitting, key=fitting.__getitem__)
    others = [u for u in fitting if u != units]
    note = f"units decided as {units} from the median segment lengths ({listing} file units)" + (
        f"; {', '.join(others)} would also be human-sized, {units} is nearest an adult's" if others else ""
    )
    return units, note


def check_segment_lengths(keypoints_m: np.ndarray, source: str, units: str, how: str) -> list[str]:
    """Refuse a skeleton whose median segment lengths (metres) are not human; returns provenance notes.

    ``units`` is the unit the reader converted from, ``how`` where it came from ('given', 'from the
    header', the guess, ...); the error names the units that would make the lengths human.
    """
    medians = median_lengths(keypoints_m)
    notes = []
    unchecked = [n for n in SEGMENTS if n not in medians]
    if unchecked:
        notes.append(f"{UNCHECKED_NOTE} (an end never observed): {', '.join(unchecked)}")
    if not medians:
        return notes
    if not _in_range(medians):
        fits = []
        for alt, alt_scale in UNIT_SCALES.items():
            if alt != units:
                scaled = {n: v * alt_scale / UNIT_SCALES[units] for n, v in medians.items()}
                if _in_range(scaled):
                    fits.append(f"in {alt} they read as {', '.join(f'{v:.3g} m' for v in scaled.values())}")
        hint = "; ".join(fits) if fits else f"no unit of {', '.join(UNIT_SCALES)} makes them human"
        raise DemoFormatError(
            f"{source}: median segment lengths {_listing(medians)} with units {units} ({how}) are not human "
            f"(expected {_ranges()}); {hint}"
        )
    notes.append(f"median segment lengths {_listing(medians)}, within the human range")
    per_frame = segment_lengths(keypoints_m)
    outside = np.zeros(len(keypoints_m), dtype=bool)
    first: tuple[int, str, float] | None = None
    for name, values in per_frame.items():
        low, high = human_range(name)
        with np.errstate(invalid="ignore"):
            bad = ~np.isnan(values) & ((values < low) | (values > high))
        if bad.any():
            frame = int(np.flatnonzero(bad)[0])
            if first is None or frame < first[0]:
                first = (frame, name, float(values[frame]))
        outside |= bad
    if first is not None:
        notes.append(
            f"{OUT_OF_RANGE_NOTE} ({_ranges()}) in {int(outside.sum())} of {len(outside)} frames "
            f"(first: frame {first[0]}, {first[1]} {first[2]:.3g} m)"
        )
    return notes


# --- shape ------------------------------------------------------------------------------------

SYMMETRY_LIMIT = 1.6
"""Largest accepted median ratio between a right and a left limb segment (either way round)."""
MIDPOINT_LIMIT = 0.35
"""Largest accepted median distance of Neck (MidHip) from the shoulders' (hips') midpoint, in shoulder (hip) widths."""
RELATIVE_TO_SHOULDERS: Mapping[str, tuple[float, float]] = {
    "upper arm": (0.35, 1.8),
    "forearm": (0.3, 1.8),
    "hip width": (0.3, 1.5),
    "torso": (0.7, 4.0),
    "nose to the shoulders": (0.0, 1.5),
    "eye distance": (0.0, 0.5),
}
"""Accepted median lengths in shoulder widths (torso: shoulders' midpoint to MidHip)."""
CROSSING_LIMIT = 0.5
"""Largest accepted median |cos| between the torso and the shoulder line (hips below the shoulders)."""


def _points(kp: np.ndarray, name: str) -> np.ndarray:
    out = np.array(kp[:, Keypoint[name], :3], dtype=np.float64)
    out[kp[:, Keypoint[name], 3] <= 0] = np.nan
    return out


def _median(values: np.ndarray) -> float:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else float("nan")


def _outside(value: float, low: float, high: float) -> bool:
    return bool(np.isfinite(value)) and not low <= value <= high


def shape_faults(keypoints: np.ndarray) -> list[str]:
    """What is not human about the skeleton's shape (empty when nothing measurable is off).

    Medians over frames of scale- and orientation-free ratios, so it runs in file units before the
    up axis is known: right and left limbs alike, limbs, hips, head and torso in proportion to the
    shoulder width, Neck and MidHip centred, hips below the shoulders, the nose away from the hips,
    the knees farther from the shoulders than the hips. Missing keypoints skip their checks.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    p = {name: _points(kp, name) for name in BODY25_NAMES[: Keypoint.LEye + 1]}  # the head and body
    faults = []
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):

        def length(a: str | np.ndarray, b: str | np.ndarray) -> np.ndarray:
            return np.linalg.norm(
                (p[a] if isinstance(a, str) else a) - (p[b] if isinstance(b, str) else b), axis=1
            )

        for what, right, left in (
            ("upper arm", ("RShoulder", "RElbow"), ("LShoulder", "LElbow")),
            ("forearm", ("RElbow", "RWrist"), ("LElbow", "LWrist")),
            ("thigh", ("RHip", "RKnee"), ("LHip", "LKnee")),
            ("shin", ("RKnee", "RAnkle"), ("LKnee", "LAnkle")),
        ):
            ratio = _median(length(*right) / length(*left))
            if _outside(ratio, 1 / SYMMETRY_LIMIT, SYMMETRY_LIMIT):
                faults.append(f"right {what} {ratio:.2f} times the left")
        width = length("RShoulder", "LShoulder")
        shoulders = (p["RShoulder"] + p["LShoulder"]) / 2
        hips = (p["RHip"] + p["LHip"]) / 2
        relative = {
            "upper arm": np.concatenate([length("RShoulder", "RElbow"), length("LShoulder", "LElbow")])
            / np.tile(width, 2),
            "forearm": np.concatenate([length("RElbow", "RWrist"), length("LElbow", "LWrist")])
            / np.tile(width, 2),
            "hip width": length("RHip", "LHip") / width,
            "torso": length("MidHip", shoulders) / width,
            "nose to the shoulders": length("Nose", shoulders) / width,
            "eye distance": length("REye", "LEye") / width,
        }
        for what, values in relative.items():
            value = _median(values)
            if _outside(value, *RELATIVE_TO_SHOULDERS[what]):
                faults.append(f"{what} {value:.2f} shoulder widths")
        for centre, mid, span, what in (
            ("Neck", shoulders, width, "shoulder"),
            ("MidHip", hips, length("RHip", "LHip"), "hip"),
        ):
            off = _median(length(centre, mid) / span)
            if _outside(off, 0.0, MIDPOINT_LIMIT):
                faults.append(f"{centre} {off:.2f} {what} widths off the {what}s' midpoint")
        torso = p["MidHip"] - shoulders
        across = p["LShoulder"] - p["RShoulder"]
        crossing = _median(np.abs(np.sum(torso * across, axis=1)) / (np.linalg.norm(torso, axis=1) * width))
        if _outside(crossing, 0.0, CROSSING_LIMIT):
            faults.append(
                f"hips not below the shoulders (torso at |cos| {crossing:.2f} to the shoulder line)"
            )
        head = p["Nose"] - shoulders
        facing = _median(
            np.sum(head * torso, axis=1) / (np.linalg.norm(head, axis=1) * np.linalg.norm(torso, axis=1))
        )
        if _outside(facing, -1.0, 0.0):
            faults.append("the nose on the hips' side of the shoulders")
        for side in "RL":
            below = _median(length(f"{side}Knee", shoulders) - length(f"{side}Hip", shoulders))
            if _outside(below, 0.0, np.inf):
                faults.append(f"the {side} knee nearer the shoulders than the {side} hip")
    return faults
