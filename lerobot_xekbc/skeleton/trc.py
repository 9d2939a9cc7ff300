"""TRC marker files (OpenSim, Pose2Sim) -> :class:`Body25Sequence`, and back.

Layout: five header lines (PathFileType; header keys; their values; ``Frame#  Time  <marker> ...``;
``X1 Y1 Z1 ...``), an optional blank line, then one tab-separated row per frame. An empty field or
NaN is a missing marker. Units come from the header, the frame rate from DataRate.

Every data row must have the column count line 4 implies (Frame#, Time, three per marker): rows
may stop early only where trailing markers are missing; a short last row in a file without a
final newline is a truncated frame and is dropped (noted).
"""

from __future__ import annotations

import itertools
import math
import re
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import (
    BODY25_NAMES,
    FRAME_RATE_RANGE,
    UNIT_SCALES,
    Body25Sequence,
    Keypoint,
    build_sequence,
    derive_midpoint,
    lacking_source_keypoints,
    missing_points,
    normalise_units,
    require_finite,
    unit_scale,
    up_rotation,
)

_ALIASES = {"hip": "MidHip", "chip": "MidHip", "pelvis": "MidHip", "midhip": "MidHip"}
MARKER_ALIASES: Mapping[str, str] = {**{n.lower(): n for n in BODY25_NAMES}, **_ALIASES}
"""Normalised marker name -> BODY25 name (BODY25 names plus Pose2Sim/HALPE variants)."""

_SIDE_SUFFIX = re.compile(r"^(.*?)[_\s.\-]([rl])$", re.IGNORECASE)


def normalise_marker_name(name: str) -> str:
    """Lower-case alphanumeric form with the side first: 'Right_Shoulder', 'shoulder_r' -> 'rshoulder'."""
    name = name.strip()
    match = _SIDE_SUFFIX.match(name)
    if match:
        name = match.group(2) + match.group(1)
    key = re.sub(r"[^0-9a-z]", "", name.lower())
    for word, side in (("right", "r"), ("left", "l")):
        if key.startswith(word):
            key = side + key[len(word) :]
    return key


def marker_to_body25(name: str) -> str | None:
    """BODY25 name of a TRC marker (case-insensitive, Pose2Sim variants), or None when it has none."""
    return MARKER_ALIASES.get(normalise_marker_name(name))


def _header(lines: list[str], path: Path) -> tuple[dict[str, str], list[tuple[str, int]], str | None]:
    if len(lines) < 5 or not lines[0].strip().lower().startswith("pathfiletype"):
        raise DemoFormatError(
            f"{path}: not a TRC file (line 1 must start with PathFileType, then four header lines)"
        )
    keys = [k.strip() for k in lines[1].split("\t")]
    values = [v.strip() for v in lines[2].split("\t")]
    header = {k.lower(): v for k, v in zip(keys, values, strict=False) if k}
    sep = "\t" if "\t" in lines[3] else None
    fields = lines[3].split(sep)
    if len(fields) < 3 or not fields[0].strip().lower().startswith("frame"):
        raise DemoFormatError(
            f"{path}: line 4 must be 'Frame#<tab>Time<tab><marker>...', got {lines[3][:60]!r}"
        )
    if sep is None:
        markers = [(name, 2 + 3 * j) for j, name in enumerate(fields[2:])]
    else:
        markers = [(name.strip(), col) for col, name in enumerate(fields) if col >= 2 and name.strip()]
    if not markers:
        raise DemoFormatError(f"{path}: line 4 names no markers")
    for (a, col_a), (b, col_b) in itertools.pairwise(markers):
        if col_b - col_a < 3:
            raise DemoFormatError(
                f"{path}: line 4: markers {a!r} (column {col_a + 1}) and {b!r} (column {col_b + 1}) overlap; "
                f"each marker needs 3 columns (X, Y, Z)"
            )
    return header, markers, sep


def _split_lines(text: str) -> list[str]:
    """Lines split at \\n, \\r\\n or \\r only, so line numbers match what an editor shows."""
    lines = re.split(r"\r\n|\r|\n", text)
    return lines[:-1] if lines and lines[-1] == "" else lines


def _fit_rows(
    data: list[tuple[int, str]],
    markers: list[tuple[str, int]],
    sep: str | None,
    path: Path,
    ends_with_newline: bool,
) -> tuple[list[tuple[int, str]], list[str]]:
    """Check each data row's column count against line 4's markers; returns the rows kept and notes.

    A row may end early only just before a marker's columns (writers that drop trailing empty
    fields), and only if some row has the full width; trailing empty fields beyond it are ignored.
    A short last row in a file without a final newline is a truncated frame: dropped, and noted.
    """
    width = max(col for _, col in markers) + 3
    starts = {col for _, col in markers}
    counts = [len(ln.split(sep)) for _, ln in data]
    notes = []

    def where(k: int) -> str:
        line, text = data[k]
        return f"{path}: line {line} (frame {text.split(sep)[0].strip()[:20]})"

    expected = (
        f"line 4 names {len(markers)} markers, so a row holds {width} (Frame#, Time, then X, Y, Z per marker)"
    )
    if counts[-1] < width and not ends_with_newline:
        if len(data) == 1:
            raise DemoFormatError(
                f"{where(0)}: the only data row holds {counts[0]} columns and the file ends there; {expected}"
            )
        notes.append(
            f"{where(len(data) - 1)} holds {counts[-1]} of {width} columns and ends the file without a "
            f"newline: a truncated last frame, dropped"
        )
        data, counts = data[:-1], counts[:-1]
    full = max(counts) >= width
    for k, count in enumerate(counts):
        if count > width and any(f.strip() for f in data[k][1].split(sep)[width:]):
            raise DemoFormatError(f"{where(k)}: {count} columns, but {expected}")
        if count < width and not (full and sep is not None and count in starts):
            why = "" if full else "; no data row has that width"
            raise DemoFormatError(f"{where(k)}: {count} columns, but {expected}{why}")
    return data, notes


def _number_table(
    rows: list[str],
    line_numbers: list[int],
    width: int,
    sep: str | None,
    path: Path,
    markers: list[tuple[str, int]],
) -> np.ndarray:
    """(rows, width) floats; empty or absent trailing fields become NaN."""
    cells = [(row.split(sep) + [""] * width)[:width] for row in rows]
    text = " ".join(" ".join([c if c.strip() else "nan" for c in row]) for row in cells)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # raised when parsing stops at a bad token
        values = np.fromstring(text, dtype=np.float64, sep=" ")
    if values.size == len(cells) * width:
        return values.reshape(len(cells), width)
    columns = {col + axis: f"{name} {'XYZ'[axis]}" for name, col in markers for axis in range(3)}
    columns.update({0: "Frame#", 1: "Time"})
    for r, row in enumerate(cells):
        for c, cell in enumerate(row):
            try:
                float(cell or "nan")
            except ValueError:
                raise DemoFormatError(
                    f"{path}: line {line_numbers[r]} (frame {row[0].strip()}), column {columns.get(c, c + 1)}: "
                    f"{cell!r} is not a number"
                ) from None
    raise DemoFormatError(f"{path}: the data rows could not be read as numbers")


def _frame_rate(header: dict[str, str], times: np.ndarray, path: Path) -> tuple[float, str]:
    """The DataRate header, else 1 / the median Time step; either must lie in FRAME_RATE_RANGE."""
    low, high = FRAME_RATE_RANGE
    try:
        rate = float(header.get("datarate", "nan"))
    except ValueError:
        rate = float("nan")
    if low <= rate <= high:
        return rate, f"fps {rate:g} from the DataRate header"
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        steps = np.diff(times[np.isfinite(times)])
        step = float(np.median(steps)) if len(steps) else float("nan")
        rate = 1.0 / step if step > 0 else float("nan")
    if low <= rate <= high:
        return rate, f"fps {rate:g} from the Time column (DataRate missing or invalid)"
    raise DemoFormatError(
        f"{path}: no usable DataRate header ({header.get('datarate', 'absent')!r}) nor Time column "
        f"(frame rates {low:g}-{high:g} Hz); pass fps="
    )


def read_trc(
    path: str | Path, *, units: str | None = None, up: str = "auto", fps: float | None = None
) -> Body25Sequence:
    """Read a TRC file; ``units`` overrides the header (or 'auto' guesses), ``up`` 'auto' or an axis.

    Markers are matched case-insensitively to BODY25 names (MidHip also as Hip/CHip/Pelvis); missing
    MidHip or Neck are derived from the hips or shoulders; other markers are ignored (noted).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DemoFormatError(f"{path}: cannot read the TRC file ({exc})") from None
    lines = _split_lines(text)
    header, markers, sep = _header(lines, path)
    notes: list[str] = []

    body_of: dict[int, int] = {}
    extras, duplicates = [], []
    for j, (name, _col) in enumerate(markers):
        target = marker_to_body25(name)
        if target is None:
            extras.append(name)
        elif Keypoint[target] in body_of:
            duplicates.append(name)
        else:
            body_of[Keypoint[target]] = j
    have = {BODY25_NAMES[k] for k in body_of}
    lacking = lacking_source_keypoints(have)
    if lacking:
        raise DemoFormatError(
            f"{path}: the TRC markers lack {', '.join(lacking)}, needed for the right arm and the torso frame; "
            f"markers in the file: {', '.join(n for n, _ in markers)} (matched case-insensitively to BODY25 names; "
            f"MidHip also as Hip, CHip or Pelvis)"
        )
    if extras:
        notes.append(f"markers without a BODY25 counterpart ignored: {', '.join(extras)}")
    if duplicates:
        notes.append(f"markers naming an already mapped keypoint ignored: {', '.join(duplicates)}")

    axis_labels = lines[4].split(sep)
    first_row = (
        4 if axis_labels and axis_labels[0].strip().isdigit() else 5
    )  # tolerate a missing X1 Y1 Z1 line
    data = [(i + 1, ln) for i, ln in enumerate(lines[first_row:], start=first_row) if ln.strip()]
    if not data:
        raise DemoFormatError(f"{path}: the TRC file has no data rows")
    data, row_notes = _fit_rows(data, markers, sep, path, text.endswith(("\n", "\r")))
    notes += row_notes
    width = max(col for _, col in markers) + 3
    table = _number_table([ln for _, ln in data], [n for n, _ in data], width, sep, path, markers)
    cols = np.array([markers[j][1] for j in body_of.values()])
    xyz = table[:, cols[:, None] + np.arange(3)]
    present = ~np.isnan(xyz).any(axis=2, keepdims=True)
    points = np.concatenate([xyz, present.astype(np.float64)], axis=2)
    names = [markers[j][0] for j in body_of.values()]
    frame_ids = table[:, 0]
    require_finite(points, names, lambda f: f"{path}: line {data[f][0]} (frame {frame_ids[f]:g})")
    kp = missing_points(len(table))
    kp[:, list(body_of)] = points
    if "MidHip" not in have:
        notes.append(derive_midpoint(kp, "MidHip", "RHip", "LHip"))
    if "Neck" not in have:
        notes.append(derive_midpoint(kp, "Neck", "RShoulder", "LShoulder"))

    declared = header.get("numframes", "")
    if declared.isascii() and declared.isdigit() and declared.lstrip("0") != str(len(table)):
        notes.append(f"header NumFrames {declared} but {len(table)} data rows read")
    if fps is None:
        fps, note = _frame_rate(header, table[:, 1], path)
        notes.append(note)
    else:
        notes.append(f"fps {float(fps):g} from the fps option")
    options = {"units": units, "up": up, "fps": fps}
    if units is None:
        try:
            units = normalise_units(header.get("units", ""))
        except DemoFormatError:
            units = "auto"
        if units == "auto":
            raise DemoFormatError(
                f"{path}: header Units {header.get('units', '<absent>')!r} is not one of {', '.join(UNIT_SCALES)}; pass units="
            )
        notes.append(f"units {units} from the header")
        units_from = "from the header"
    else:
        units_from = "given"
    return build_sequence(
        kp,
        fps=fps,
        units=units,
        up=up,
        fmt="trc",
        files=[str(path)],
        options=options,
        notes=notes,
        units_from=units_from,
    )


def write_trc(seq: Body25Sequence, path: str | Path, units: str = "m", up: str = "y") -> Path:
    """Write the 25 BODY25 keypoints as TRC markers (missing = empty fields); ``up`` = file up axis."""
    path = Path(path)
    pts = seq.keypoints[:, :, :3] @ up_rotation(up) / unit_scale(units)
    header = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{seq.fps!r}\t{seq.fps!r}\t{seq.num_frames}\t{len(BODY25_NAMES)}\t{units}\t{seq.fps!r}\t1\t{seq.num_frames}",
        "Frame#\tTime\t" + "\t\t\t".join(BODY25_NAMES) + "\t\t",
        "\t\t" + "\t".join(f"{a}{j + 1}" for j in range(len(BODY25_NAMES)) for a in "XYZ"),
        "",
    ]
    rows = [
        f"{i + 1}\t{t!r}\t" + "\t".join("" if math.isnan(v) else repr(v) for v in frame.ravel().tolist())
        for i, (t, frame) in enumerate(zip(seq.times.tolist(), pts, strict=True))
    ]
    path.write_text("\n".join(header + rows) + "\n", encoding="utf-8")
    return path
