"""Fuzzing the readers: valid files, mutated, must read as a human-sized skeleton, or say it is not,
or raise one of our errors; never another exception.

"Say it is not": a returned sequence's measurable median segment lengths lie in the human range
(the readers refuse others), frames outside it are listed in a note starting with
``OUT_OF_RANGE_NOTE`` and segments that cannot be measured in one starting with ``UNCHECKED_NOTE``.
"""

from __future__ import annotations

import copy
import json
import re
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import skeleton_fixtures as fx
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.skeleton import BODY25_NAMES, Body25Sequence, load_demo
from lerobot_xekbc.skeleton.plausibility import HUMAN_RANGE_M, OUT_OF_RANGE_NOTE, UNCHECKED_NOTE

FUZZ = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
NO_NUMPY_WARNINGS = pytest.mark.filterwarnings(
    "error::RuntimeWarning"
)  # overflow warnings would reach stderr

SEGMENTS = {
    "right upper arm": ("RShoulder", "RElbow", "upper arm"),
    "right forearm": ("RElbow", "RWrist", "forearm"),
    "left upper arm": ("LShoulder", "LElbow", "upper arm"),
    "left forearm": ("LElbow", "LWrist", "forearm"),
    "shoulder width": ("RShoulder", "LShoulder", "shoulder width"),
}
HOSTILE_TOKENS = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e309",
    "1e-320",
    "0",
    "-0",
    "abc",
    "",
    " ",
    "9" * 5000,
    "1_000",
    "0x10",
    "1e5000",
    "\u00b2",
    "--1",
    "1.2.3",
    "[" * 5000,
]
HOSTILE_VALUES = [
    float("nan"),
    float("inf"),
    -float("inf"),
    1e308,
    -1e308,
    10**400,
    -(10**30),
    0,
    -1,
    1e-320,
    "abc",
    "",
    "12",
    None,
    True,
    [],
    {},
    [[1, 2], [3]],
    [1.0] * 7,
    {"x": 1},
]


def assert_human_or_said(seq: Any) -> None:
    """A reader's result: a sequence whose segment lengths are human, or whose notes say they are not."""
    assert isinstance(seq, Body25Sequence)
    kp = seq.keypoints
    notes = seq.source.notes
    outside_somewhere = False
    for segment, (a, b, kind) in SEGMENTS.items():
        ia, ib = BODY25_NAMES.index(a), BODY25_NAMES.index(b)
        both = (kp[:, ia, 3] > 0) & (kp[:, ib, 3] > 0)
        if not both.any():
            assert any(n.startswith(UNCHECKED_NOTE) and segment in n for n in notes), (segment, notes)
            continue
        with np.errstate(over="ignore"):
            lengths = np.linalg.norm(kp[both, ia, :3] - kp[both, ib, :3], axis=1)
        low, high = HUMAN_RANGE_M[kind]
        assert low <= float(np.median(lengths)) <= high, (segment, float(np.median(lengths)), notes)
        outside_somewhere |= bool(((lengths < low) | (lengths > high)).any())
    if outside_somewhere:
        assert any(n.startswith(OUT_OF_RANGE_NOTE) for n in notes), notes


def read_or_refuse(path: Path, **options: Any) -> None:
    """Read ``path``; our errors are an acceptable answer, anything else propagates and fails."""
    try:
        seq = load_demo(path, **options)
    except XekbcError:
        return
    assert_human_or_said(seq)


# --- mutations ----------------------------------------------------------------------------------


@st.composite
def mutated_bytes(draw: st.DrawFn, valid: bytes, sep: bytes) -> bytes:
    """``valid`` with one to three mutations: truncation, lines or fields deleted or duplicated,
    hostile tokens, random or non-UTF-8 bytes."""
    data = valid
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(
            st.sampled_from(
                [
                    "token",
                    "token",
                    "token",
                    "field",
                    "field",
                    "line",
                    "line",
                    "truncate",
                    "bytes",
                    "not utf-8",
                ]
            )
        )
        if kind == "truncate":
            data = data[: draw(st.integers(0, len(data)))]
        elif kind == "line":
            lines = data.split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            lines[i : i + 1] = [] if draw(st.booleans()) else [lines[i], lines[i]]
            data = b"\n".join(lines)
        elif kind in ("field", "token"):
            lines = data.split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            fields = lines[i].split(sep)
            j = draw(st.integers(0, len(fields) - 1))
            if kind == "field":
                fields[j : j + 1] = [] if draw(st.booleans()) else [fields[j], fields[j]]
            else:
                fields[j] = draw(st.sampled_from(HOSTILE_TOKENS)).encode()
            lines[i] = sep.join(fields)
            data = b"\n".join(lines)
        elif kind == "bytes":
            at = draw(st.integers(0, len(data)))
            data = data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at:]
        else:
            at = draw(st.integers(0, len(data)))
            data = data[:at] + b"\xff\xfe\xc3" + data[at:]
    return data


@st.composite
def mutated_tree(draw: st.DrawFn, doc: Any) -> Any:
    """A deep copy of a JSON document with a node somewhere replaced, deleted, duplicated or cut short."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        parent, key, node = None, None, doc
        for _ in range(draw(st.integers(1, 7))):
            if isinstance(node, dict) and node:
                step: Any = draw(st.sampled_from(sorted(node)))
            elif isinstance(node, list) and node:
                step = draw(st.integers(0, len(node) - 1))
            else:
                break
            parent, key, node = node, step, node[step]
        if parent is None:
            continue
        action = draw(st.sampled_from(["replace", "delete", "duplicate", "shorten"]))
        if action == "replace":
            parent[key] = copy.deepcopy(draw(st.sampled_from(HOSTILE_VALUES)))
        elif action == "delete":
            del parent[key]
        elif action == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(node))
        elif isinstance(node, list) and node:
            del node[draw(st.integers(0, len(node) - 1)) :]
    return doc


def _workdir() -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(prefix="xekbc_fuzz_")


# --- valid inputs -------------------------------------------------------------------------------

FRAMES = 8
TRC = fx.trc_text(
    list(BODY25_NAMES), fx.opensim_from_world(fx.world_body(FRAMES)) * 1000, units="mm"
).encode()
BVH = fx.bvh_text(fx.MB_HIERARCHY, fx.bvh_motion(FRAMES)).encode()
AZURE = fx.azure_document(FRAMES)
_BODY = fx.with_confidence(fx.camera_from_world(fx.world_body(FRAMES)), 0.9)
_HAND = fx.with_confidence(fx.camera_from_world(fx.world_hand(FRAMES)), 0.8)
OPENPOSE = [{"version": 1.3, "people": [fx.openpose_person(_BODY[i], hand=_HAND[i])]} for i in range(FRAMES)]


def _trc_cell(value: str, frame: int = 3, column: int = 2 + 3 * 4) -> bytes:
    """TRC with one data cell (default: frame 3, RWrist X) replaced."""
    lines = TRC.split(b"\n")
    row = next(i for i, ln in enumerate(lines) if ln.startswith(f"{frame}\t".encode()))
    cells = lines[row].split(b"\t")
    cells[column] = value.encode()
    lines[row] = b"\t".join(cells)
    return b"\n".join(lines)


def _person(**changes: Any) -> dict:
    doc = copy.deepcopy(OPENPOSE[0])
    doc["people"][0].update(changes)
    return doc


def _azure(frame: int = 2, **changes: Any) -> bytes:
    doc = copy.deepcopy(AZURE)
    doc["frames"][frame]["bodies"][0].update(changes)
    return json.dumps(doc).encode()


def _openpose_folder(
    root: Path, docs: list[Any], numbers: list[int] | None = None, raw: dict[int, bytes] | None = None
) -> Path:
    folder = root / "op"
    folder.mkdir()
    numbers = list(range(len(docs))) if numbers is None else numbers
    for i, (n, doc) in enumerate(zip(numbers, docs, strict=True)):
        path = folder / f"take_{n:012d}_keypoints.json"
        path.write_bytes(raw[i] if raw and i in raw else json.dumps(doc).encode())
    return folder


def test_the_valid_inputs_read_as_human_skeletons():
    with _workdir() as tmp:
        root = Path(tmp)
        (root / "demo.trc").write_bytes(TRC)
        (root / "demo.bvh").write_bytes(BVH)
        (root / "demo.json").write_text(json.dumps(AZURE))
        for path in (
            root / "demo.trc",
            root / "demo.bvh",
            root / "demo.json",
            _openpose_folder(root, OPENPOSE),
        ):
            seq = load_demo(path)
            assert seq.num_frames == FRAMES
            assert_human_or_said(seq)
            assert not any(n.startswith(OUT_OF_RANGE_NOTE) for n in seq.source.notes)


# --- the fuzzing --------------------------------------------------------------------------------


@NO_NUMPY_WARNINGS
@FUZZ
@given(mutated_bytes(TRC, b"\t"), st.sampled_from([{}, {"units": "auto"}, {"units": "m"}]))
@example(
    TRC.replace(b"30\t30\t8\t", b"30\t30\t" + b"9" * 5000 + b"\t"), {}
)  # NumFrames past int()'s digit limit
@example(_trc_cell("1e308"), {})  # one coordinate near the float limit: lengths overflow
@example(_trc_cell("-1e308", column=2 + 3 * 3), {"units": "auto"})
@example(_trc_cell("1e300"), {})
@example(TRC.replace(b"30\t30\t8", b"1e-300\t30\t8"), {})  # a DataRate that makes no sense
@example(TRC[: len(TRC) // 2], {})  # truncated mid-row
def test_trc_reader_on_mutated_files(content: bytes, options: dict) -> None:
    with _workdir() as tmp:
        path = Path(tmp) / "demo.trc"
        path.write_bytes(content)
        read_or_refuse(path, **options)


@NO_NUMPY_WARNINGS
@FUZZ
@given(mutated_bytes(BVH, b" "), st.sampled_from([{}, {"units": "auto"}, {"units": "mm", "up": "auto"}]))
@example(BVH.replace(b"CHANNELS 6", "CHANNELS \u00b2".encode()), {})  # a digit int() does not read
@example(BVH.replace(b"Frames: 8", b"Frames: " + b"9" * 5000), {})
@example(BVH.replace(b"OFFSET 0.000000 20.000000 0.000000", b"OFFSET 0.000000 1e308 0.000000", 1), {})
@example(re.sub(rb"Frame Time: \S+", b"Frame Time: 1e-300", BVH), {})
def test_bvh_reader_on_mutated_files(content: bytes, options: dict) -> None:
    with _workdir() as tmp:
        path = Path(tmp) / "demo.bvh"
        path.write_bytes(content)
        read_or_refuse(path, **options)


@NO_NUMPY_WARNINGS
@FUZZ
@given(
    st.one_of(
        mutated_tree(AZURE).map(lambda d: json.dumps(d).encode()),
        mutated_bytes(json.dumps(AZURE, indent=1).encode(), b","),
    ),
    st.sampled_from([{}, {"body": "largest"}, {"max_gap_frames": 5}]),
)
@example(_azure(body_id=[1]), {})  # an unhashable body id
@example(_azure(joint_positions=[[10**400, 0, 0]] * 32), {})  # an integer no float holds
@example(_azure(joint_positions=[[1e308, -1e308, 1e308]] * 32), {"body": "largest"})
@example(json.dumps(AZURE).encode().replace(b'"frame_id": 3', b'"frame_id": ' + b"9" * 5000), {})
@example(b'{"frames": ' + b"[" * 5000, {})  # nesting deeper than the JSON parser recurses
@example(
    json.dumps(
        {**AZURE, "frames": AZURE["frames"][:-1] + [{**AZURE["frames"][-1], "timestamp_usec": 10**21}]}
    ).encode(),
    {"max_gap_frames": 5},
)  # a timestamp far ahead: refused before allocating
def test_azure_kinect_reader_on_mutated_files(content: bytes, options: dict) -> None:
    with _workdir() as tmp:
        path = Path(tmp) / "body.json"
        path.write_bytes(content)
        read_or_refuse(path, **options)  # format detected from the content
        read_or_refuse(path, format="azure_kinect", **options)


@NO_NUMPY_WARNINGS
@FUZZ
@given(
    st.integers(0, FRAMES - 1),
    st.one_of(
        mutated_tree(OPENPOSE[0]).map(lambda d: ("tree", d)),
        mutated_bytes(json.dumps(OPENPOSE[0], indent=1).encode(), b",").map(lambda b: ("bytes", b)),
    ),
    st.one_of(st.none(), st.integers(0, 10**13)),
    st.sampled_from(
        [{}, {"model": "BODY_25B"}, {"model": "COCO"}, {"units": "m"}, {"max_gap_frames": 5}, {"person": -1}]
    ),
)
@example(2, ("tree", _person(person_id=[10**400])), None, {})  # an integer no float holds
@example(2, ("tree", _person(person_id=[10**400])), None, {"person": -1})
@example(
    2,
    (
        "tree",
        _person(pose_keypoints_3d=[1e308, -1e308, 1e308, 1.0, -1e308, 1e308, -1e308, 1.0] * 12 + [0.0] * 4),
    ),
    None,
    {},
)  # coordinates whose differences overflow
@example(2, ("tree", _person(pose_keypoints_3d=["1"] * 100)), None, {})
@example(2, ("bytes", json.dumps(OPENPOSE[0]).encode().replace(b"[-1]", b"[" + b"9" * 5000 + b"]")), None, {})
@example(2, ("bytes", b'{"people": ' + b"[" * 5000), None, {})
@example(7, ("tree", OPENPOSE[7]), 10**12, {})  # one file renamed far ahead: refused before allocating
def test_openpose_reader_on_mutated_folders(
    which: int, mutation: tuple, renumber: int | None, options: dict
) -> None:
    kind, value = mutation
    docs = list(OPENPOSE)
    raw = {}
    if kind == "tree":
        docs[which] = value
    else:
        raw[which] = value
    numbers = list(range(FRAMES))
    if renumber is not None and renumber not in numbers:
        numbers[which] = renumber  # one file renamed to another frame number
    with _workdir() as tmp:
        folder = _openpose_folder(Path(tmp), docs, numbers, raw)
        read_or_refuse(folder, **options)
