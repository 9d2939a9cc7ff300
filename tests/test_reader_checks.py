"""What the readers refuse: rows against headers, frame numbers before allocating, units and models
against the skeleton's own geometry."""

from __future__ import annotations

import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.demonstration import DemonstrationOptions, load_demonstration
from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import (
    BODY25_NAMES,
    Keypoint,
    azure_kinect_from_dict,
    read_bvh,
    read_openpose_folder,
    read_trc,
)
from lerobot_xekbc.skeleton.openpose import BODY_25B_NAMES, COCO_NAMES, MAX_INSERTED_FRAMES
from lerobot_xekbc.skeleton.plausibility import OUT_OF_RANGE_NOTE, UNCHECKED_NOTE, median_lengths

ALL = list(BODY25_NAMES)


def _trc(tmp_path: Path, frames: int = 6, units: str = "m", scale: float = 1.0, **layout) -> Path:
    pts = fx.opensim_from_world(fx.world_body(frames)) * scale
    path = tmp_path / "demo.trc"
    path.write_text(fx.trc_text(ALL, pts, units=units, **layout))
    return path


def _rows(path: Path) -> tuple[list[str], int]:
    lines = path.read_text().splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.startswith("1\t"))
    return lines, first


def _cam(points_m: np.ndarray, conf: float = 0.9) -> np.ndarray:
    return fx.with_confidence(fx.camera_from_world(points_m), conf)


def _model_points(names: tuple[str, ...], frames: int = fx.FRAMES) -> np.ndarray:
    world = fx.world_body(frames)
    neck = world[:, Keypoint.Neck]
    extra = {"UpperNeck": neck + [0, 0, 0.08], "HeadTop": neck + [0, 0, 0.28]}
    return _cam(
        np.stack([world[:, BODY25_NAMES.index(n)] if n in BODY25_NAMES else extra[n] for n in names], axis=1)
    )


def _folder(tmp_path: Path, raw: np.ndarray, name: str = "op", numbers: list[int] | None = None) -> Path:
    fx.write_openpose_frames(tmp_path / name, [[fx.openpose_person(r)] for r in raw], numbers=numbers)
    return tmp_path / name


def xekbc(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    return subprocess.run(
        [sys.executable, "-m", "lerobot_xekbc.cli.main", *args], capture_output=True, text=True, env=env
    )


# --- row widths ---------------------------------------------------------------------------------


def test_trc_rows_missing_a_markers_columns_are_refused_naming_line_frame_and_counts(tmp_path):
    path = _trc(tmp_path)
    lines, first = _rows(path)
    start = (
        2 + 3 * Keypoint.RElbow
    )  # RElbow's three columns dropped from every row: later markers would shift
    for i in range(first, len(lines)):
        cells = lines[i].split("\t")
        lines[i] = "\t".join(cells[:start] + cells[start + 3 :])
    path.write_text("\n".join(lines) + "\n")
    width = 2 + 3 * 25
    with pytest.raises(
        DemoFormatError,
        match=rf"demo.trc: line {first + 1} \(frame 1\): {width - 3} columns, but line 4 "
        rf"names 25 markers, so a row holds {width} .*no data row has that width",
    ):
        read_trc(path)


def test_trc_rows_longer_than_the_header_or_short_mid_marker_are_refused(tmp_path):
    path = _trc(tmp_path)
    lines, first = _rows(path)
    longer = list(lines)
    longer[first + 2] += "\t1.0\t2.0\t3.0"
    path.write_text("\n".join(longer) + "\n")
    with pytest.raises(
        DemoFormatError, match=rf"line {first + 3} \(frame 3\): {2 + 3 * 25 + 3} columns, but line 4"
    ):
        read_trc(path)
    shorter = list(lines)
    shorter[first + 1] = "\t".join(shorter[first + 1].split("\t")[:-1])  # ends inside the last marker
    path.write_text("\n".join(shorter) + "\n")
    with pytest.raises(DemoFormatError, match=rf"line {first + 2} \(frame 2\): {2 + 3 * 25 - 1} columns"):
        read_trc(path)


def test_trc_truncated_last_row_is_dropped_and_noted(tmp_path):
    path = _trc(tmp_path, frames=6)
    text = path.read_text()
    cut = text.rstrip("\n")
    cut = cut[: cut.rindex("\t", 0, len(cut) - 40)]  # the file ends mid-row, without a newline
    path.write_text(cut)
    seq = read_trc(path)
    assert seq.num_frames == 5
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(6)[:5], atol=1e-9)
    assert any("a truncated last frame, dropped" in n and "(frame 6)" in n for n in seq.source.notes)
    path.write_text(text.rstrip("\n"))  # a complete last row without a final newline is kept
    assert read_trc(path).num_frames == 6


def test_trc_overlapping_marker_columns_are_refused(tmp_path):
    path = _trc(tmp_path)
    lines = path.read_text().split("\n")
    lines[3] = lines[3].replace("RShoulder\t\t\t", "RShoulder\t", 1)
    path.write_text("\n".join(lines))
    with pytest.raises(
        DemoFormatError, match=r"line 4: markers 'RShoulder' \(column 9\) and 'RElbow' \(column 10\) overlap"
    ):
        read_trc(path)


def test_bvh_rows_are_checked_one_by_one(tmp_path):
    path = tmp_path / "demo.bvh"
    path.write_text(fx.bvh_text(fx.MB_HIERARCHY, fx.bvh_motion(4)))
    lines = path.read_text().split("\n")
    width = fx.bvh_motion(1).shape[1]
    last = len(lines) - 2  # the final line is empty
    moved = lines[last - 1].split()
    lines[last - 1] = " ".join(
        moved[:-1]
    )  # one value short in frame 2 and one too many in frame 3: same total
    lines[last] = lines[last] + " " + moved[-1]
    path.write_text("\n".join(lines))
    with pytest.raises(
        DemoFormatError,
        match=rf"demo.bvh: line {last} \(frame 2\): {width - 1} values, the HIERARCHY has {width} channels",
    ):
        read_bvh(path)


def test_azure_joint_counts_and_body_ids_are_checked():
    doc = fx.azure_document(3)
    doc["joint_names"] = doc["joint_names"] + ["EXTRA"]
    with pytest.raises(
        DemoFormatError,
        match=r"frames\[0\] \(frame_id 0\), bodies\[0\]: joint_positions has shape \(32, 3\): "
        r"32 joints, joint_names lists 33",
    ):
        azure_kinect_from_dict(doc, source="k.json")
    doc = fx.azure_document(3)
    doc["frames"][1]["bodies"][0]["body_id"] = [1]
    with pytest.raises(
        DemoFormatError, match=r"frames\[1\] \(frame_id 1\), bodies\[0\]: body_id must be an integer"
    ):
        azure_kinect_from_dict(doc)


def test_openpose_keypoint_list_lengths_are_checked(tmp_path):
    raw = _cam(fx.world_body(3))
    frames = [[fx.openpose_person(r, pose_2d=np.ones((25, 3)))] for r in raw]
    frames[1][0]["pose_keypoints_2d"] = [1.0] * 74
    fx.write_openpose_frames(tmp_path / "op", frames)
    with pytest.raises(
        DemoFormatError,
        match=r"000001_keypoints.json: people\[0\].pose_keypoints_2d has 74 numbers, not a multiple of 3",
    ):
        read_openpose_folder(tmp_path / "op")
    frames[1][0]["pose_keypoints_2d"] = [1.0] * 54
    fx.write_openpose_frames(tmp_path / "op", frames)
    with pytest.raises(
        DemoFormatError,
        match=r"people\[0\] has 18 keypoints in pose_keypoints_2d but 25 in pose_keypoints_3d",
    ):
        read_openpose_folder(tmp_path / "op")
    frames[1][0]["pose_keypoints_2d"] = []
    frames[1][0]["pose_keypoints_3d"] = frames[1][0]["pose_keypoints_3d"][:96]
    fx.write_openpose_frames(tmp_path / "op", frames)
    with pytest.raises(
        DemoFormatError,
        match=r"000001_keypoints.json: people\[0\].pose_keypoints_3d: 24 keypoints per person",
    ):
        read_openpose_folder(tmp_path / "op")
    frames[1][0]["pose_keypoints_3d"] = ["1"] * 100
    fx.write_openpose_frames(tmp_path / "op", frames)
    with pytest.raises(DemoFormatError, match=r"pose_keypoints_3d must be a flat list of numbers"):
        read_openpose_folder(tmp_path / "op")


# --- frame numbers before allocating ------------------------------------------------------------


def test_a_file_renamed_far_ahead_is_refused_before_allocating(tmp_path):
    folder = _folder(tmp_path, _cam(fx.world_body(30)), numbers=list(range(1000, 1029)) + [1_000_000_000])
    renamed = folder / "video_001000000000_keypoints.json"
    tracemalloc.start()
    try:
        with pytest.raises(
            DemoFormatError,
            match=rf"{renamed}: frame number 1000000000 follows 1028 .*"
            r"999998971 absent frames, more than max_gap_frames 5",
        ):
            read_openpose_folder(folder, max_gap_frames=5)
        with pytest.raises(
            DemoFormatError,
            match=rf"{renamed}: .*leave 999998971 absent frames \(at most {MAX_INSERTED_FRAMES}\)",
        ):
            read_openpose_folder(folder)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20e6, f"{peak / 1e6:.0f} MB allocated before refusing"
    with pytest.raises(DemoFormatError, match="more than max_gap_frames 5 can fill"):
        load_demonstration(folder)  # the preparation's gap limit reaches the reader
    result = xekbc("demo-info", str(folder))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert (
        len(result.stderr.strip().splitlines()) == 1 and "video_001000000000_keypoints.json" in result.stderr
    )


def test_short_numbering_gaps_within_the_limit_are_still_missing_frames(tmp_path):
    folder = _folder(tmp_path, _cam(fx.world_body(10)), numbers=[0, 1, 2, 3, 7, 8, 9, 10, 11, 12])
    seq = read_openpose_folder(folder, max_gap_frames=3)
    assert seq.num_frames == 13 and seq.missing_mask()[4:7].all()
    with pytest.raises(DemoFormatError, match="3 absent frames, more than max_gap_frames 2"):
        read_openpose_folder(folder, max_gap_frames=2)
    demo = load_demonstration(folder, DemonstrationOptions(max_gap_frames=3, smoothing_hz=None))
    assert demo.sequence.num_frames == 13


def test_azure_timestamp_jumps_are_refused_before_allocating():
    doc = fx.azure_document(6)
    doc["frames"][5]["timestamp_usec"] = 10**15
    with pytest.raises(
        DemoFormatError,
        match=r"k.json: frames\[5\] \(frame_id 5\): timestamp 1000000000000000 leaves .* "
        r"more than max_gap_frames 5",
    ):
        azure_kinect_from_dict(doc, source="k.json", max_gap_frames=5)
    with pytest.raises(
        DemoFormatError, match=rf"frames\[5\] .*dropped frames at 30 fps \(at most {MAX_INSERTED_FRAMES}\)"
    ):
        azure_kinect_from_dict(doc, source="k.json")


# --- units --------------------------------------------------------------------------------------


def test_given_units_that_make_the_arm_inhuman_are_refused_naming_the_fitting_unit(tmp_path):
    path = _trc(tmp_path, units="m", scale=1000.0)  # millimetre numbers under a header saying m
    with pytest.raises(
        DemoFormatError,
        match=r"right upper arm 300 m, right forearm 250 m, .* with units m "
        r"\(from the header\) are not human .*; in mm they read as 0.3 m, 0.25 m",
    ):
        read_trc(path)
    seq = read_trc(path, units="mm")
    assert median_lengths(seq.keypoints)["right forearm"] == pytest.approx(0.25)
    folder = fx.openpose_camera_folder(tmp_path / "op", frames=6, hand=False)
    result = xekbc("demo-info", str(folder), "--units", "m")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert (
        "with units m (given) are not human" in result.stderr and "in mm they read as 0.3 m" in result.stderr
    )


def test_guessed_units_say_what_was_guessed_when_the_arms_do_not_fit(tmp_path):
    world = fx.world_body(6)
    arm = [Keypoint.RElbow, Keypoint.RWrist, Keypoint.LElbow, Keypoint.LWrist]
    shoulders = world[:, [Keypoint.RShoulder, Keypoint.RShoulder, Keypoint.LShoulder, Keypoint.LShoulder]]
    world[:, arm] = shoulders + (world[:, arm] - shoulders) * 10  # arms ten times too long for the shoulders
    path = tmp_path / "long.trc"
    path.write_text(fx.trc_text(ALL, fx.opensim_from_world(world) * 1000, units="mm"))
    with pytest.raises(
        DemoFormatError,
        match=r"long.trc: median segment lengths right upper arm 3000, .* shoulder width 360 \(file units\) "
        r"are human-sized in none of m, cm, mm, inch",
    ):
        read_trc(path, units="auto")


def test_frames_outside_the_human_range_are_noted_not_hidden(tmp_path):
    raw = _cam(fx.world_body(8))
    raw[5, Keypoint.RWrist, :3] += 2000.0  # one frame's wrist two metres off
    seq = read_openpose_folder(_folder(tmp_path, raw))
    note = next(n for n in seq.source.notes if n.startswith(OUT_OF_RANGE_NOTE))
    assert "in 1 of 8 frames (first: frame 5, right forearm" in note
    clean = read_openpose_folder(_folder(tmp_path, _cam(fx.world_body(8)), name="clean"))
    assert not any(n.startswith(OUT_OF_RANGE_NOTE) for n in clean.source.notes)
    assert any("median segment lengths right upper arm 0.3 m" in n for n in clean.source.notes)


def test_segments_never_observed_are_named_as_unchecked(tmp_path):
    names = ["RShoulder", "RElbow", "RWrist", "LShoulder", "RHip", "LHip"]
    pts = fx.opensim_from_world(fx.world_body(4)[:, [BODY25_NAMES.index(n) for n in names]])
    path = tmp_path / "arm.trc"
    path.write_text(fx.trc_text(names, pts))
    notes = read_trc(path).source.notes
    assert f"{UNCHECKED_NOTE} (an end never observed): left upper arm, left forearm" in notes


def test_frame_rates_outside_the_plausible_range_are_refused(tmp_path):
    path = _trc(tmp_path)
    with pytest.raises(DemoFormatError, match=r"demo.trc: frame rate 1e-09 Hz is outside 0.1-100000 Hz"):
        read_trc(path, fps=1e-9)
    text = path.read_text().split("\n")
    text[2] = text[2].replace("30\t", "1e12\t", 1)
    path.write_text("\n".join(text))
    assert read_trc(path).fps == pytest.approx(
        30.0, rel=1e-3
    )  # DataRate implausible: the Time column decides


# --- keypoint models ----------------------------------------------------------------------------


def test_forcing_body_25b_on_body_25_data_is_refused_naming_body_25(tmp_path):
    folder = _folder(tmp_path, _model_points(BODY25_NAMES))
    with pytest.raises(
        DemoFormatError,
        match=r"do not form a human skeleton as BODY_25B \(given\): .*right upper arm 0.51 "
        r"times the left.*; they do as BODY_25: pass model='BODY_25' or 'auto'",
    ):
        read_openpose_folder(folder, model="BODY_25B")
    assert any(
        "skeleton shape fits BODY_25" in n for n in read_openpose_folder(folder, model="BODY_25").source.notes
    )
    result = xekbc("demo-info", str(folder), "--model", "BODY_25B")
    assert (
        result.returncode == 2
        and "they do as BODY_25" in result.stderr
        and len(result.stderr.strip().splitlines()) == 1
    )


def test_forcing_body_25_on_body_25b_data_is_refused_naming_body_25b(tmp_path):
    folder = _folder(tmp_path, _model_points(BODY_25B_NAMES))
    with pytest.raises(
        DemoFormatError, match=r"as BODY_25 \(given\): .*; they do as BODY_25B: pass model='BODY_25B'"
    ):
        read_openpose_folder(folder, model="BODY_25")
    np.testing.assert_allclose(
        read_openpose_folder(folder, model="BODY_25B").keypoints[..., :3], fx.world_body(), atol=1e-9
    )


def test_eighteen_keypoints_that_are_not_coco_are_refused(tmp_path):
    raw = _model_points(COCO_NAMES)
    assert read_openpose_folder(_folder(tmp_path, raw, "coco")).num_frames == fx.FRAMES
    shuffled = raw[:, [0, 1, 8, 9, 10, 11, 12, 13, 2, 3, 4, 5, 6, 7, 14, 15, 16, 17]]  # arms and legs swapped
    with pytest.raises(
        DemoFormatError, match=r"do not form a human skeleton as COCO \(detected\): .*shoulder widths"
    ):
        read_openpose_folder(_folder(tmp_path, shuffled, "shuffled"))


def test_corrupt_far_coordinates_are_refused_naming_frame_and_keypoint(tmp_path):
    path = _trc(tmp_path, units="mm", scale=1000.0)
    lines, first = _rows(path)
    cells = lines[first + 2].split("\t")
    cells[2 + 3 * Keypoint.RWrist] = "1e9"  # a kilometre-scale wrist in millimetres
    lines[first + 2] = "\t".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        DemoFormatError,
        match=r"demo.trc: frame 2: keypoint RWrist at .* m, farther than 10000 m from the origin",
    ):
        read_trc(path)


def test_resampling_refuses_outputs_too_long_to_hold():
    from lerobot_xekbc.skeleton.resample import MAX_RESAMPLED_FRAMES, resample

    seq = fx.synthetic_sequence(20, hand=False)
    slow = type(seq)(seq.keypoints, 0.01, None, seq.source)  # 20 frames over 1900 s
    with pytest.raises(
        DemoFormatError, match=rf"to 1000 fps would make 1.9e\+06 frames \(at most {MAX_RESAMPLED_FRAMES}\)"
    ):
        resample(slow, 1000.0)
    assert resample(slow, 1.0).num_frames == 1901
