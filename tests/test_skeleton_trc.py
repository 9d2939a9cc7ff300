"""TRC marker files: layout tolerance, marker names, units and axes against the ground truth."""

from __future__ import annotations

import time

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import BODY25_NAMES, Keypoint, load_demo, read_trc, write_trc

ARM_AND_TORSO = ["RShoulder", "RElbow", "RWrist", "LShoulder", "RHip", "LHip"]


def _markers(
    names: list[str], source_names: list[str] | None = None, frames: int = fx.FRAMES, scale: float = 1.0
):
    """(T, M, 3) OpenSim-axes points for BODY25 ``names`` (written under ``source_names``)."""
    world = fx.world_body(frames)
    pts = fx.opensim_from_world(world[:, [BODY25_NAMES.index(n) for n in names]]) * scale
    return source_names or names, pts


def test_write_read_round_trip(tmp_path):
    seq = fx.synthetic_sequence()
    back = read_trc(write_trc(seq, tmp_path / "demo.trc"))
    np.testing.assert_allclose(back.keypoints[..., :3], fx.world_body(), atol=1e-9)
    assert back.fps == fx.FPS and back.source.format == "trc" and back.hand_right is None
    assert "up axis detected as y" in " | ".join(back.source.notes)
    mm = read_trc(write_trc(seq, tmp_path / "mm.trc", units="mm", up="z"), up="z")
    np.testing.assert_allclose(mm.keypoints[..., :3], fx.world_body(), atol=1e-9)
    assert "units mm from the header" in mm.source.notes


@pytest.mark.parametrize(
    "layout",
    [
        {},
        {"crlf": True},
        {"blank_line": False},
        {"trailing_tabs": True},
        {"crlf": True, "short_rows": True},
    ],
)
def test_layout_variants_read_the_same(tmp_path, layout):
    names, pts = _markers(list(BODY25_NAMES))
    pts[4, -1] = np.nan  # last marker missing: a short row when trailing empty fields are dropped
    pts[6, Keypoint.RElbow] = np.nan
    path = tmp_path / "demo.trc"
    path.write_bytes(fx.trc_text(names, pts, units="m", **layout).encode())
    seq = read_trc(path)
    expected = fx.world_body()
    expected[4, -1] = np.nan
    expected[6, Keypoint.RElbow] = np.nan
    np.testing.assert_allclose(seq.keypoints[..., :3], expected, atol=1e-9, equal_nan=True)
    assert seq.missing_mask().sum() == 2 and seq.confidence("RWrist").min() == 1.0


def test_pose2sim_names_derive_missing_torso_points(tmp_path):
    names = [
        "Nose",
        "Head",
        "RShoulder",
        "RElbow",
        "RWrist",
        "LShoulder",
        "LElbow",
        "LWrist",
        "RHip",
        "LHip",
        "RKnee",
    ]
    written = [
        "nose",
        "Head",
        "RSHOULDER",
        "R_Elbow",
        "right_wrist",
        "LShoulder",
        "lelbow",
        "wrist_l",
        "RHip",
        "LHip",
        "RKnee",
    ]
    _, pts = _markers(["Nose", "Nose"] + names[2:], frames=6)
    pts[:, 1] += [0.0, 0.2, 0.0]  # Head somewhere above the nose
    path = tmp_path / "pose2sim.trc"
    path.write_text(fx.trc_text(written, pts * 1000, units="mm"))
    seq = read_trc(path)
    truth = fx.world_body(6)
    kept = [Keypoint[n] for n in names if n != "Head"]
    np.testing.assert_allclose(seq.keypoints[:, kept, :3], truth[:, kept], atol=1e-9)
    np.testing.assert_allclose(seq.positions("MidHip"), truth[:, Keypoint.MidHip], atol=1e-9)
    np.testing.assert_allclose(seq.positions("Neck"), truth[:, Keypoint.Neck], atol=1e-9)
    notes = " | ".join(seq.source.notes)
    assert (
        "MidHip derived as the mean of RHip and LHip" in notes
        and "Neck derived as the mean of RShoulder and LShoulder" in notes
    )
    assert "markers without a BODY25 counterpart ignored: Head" in notes
    assert seq.missing_mask()[:, Keypoint.RAnkle].all()


@pytest.mark.parametrize("hip_name", ["Hip", "CHip", "midhip"])
def test_centre_hip_variants(tmp_path, hip_name):
    names, pts = _markers(["RShoulder", "RElbow", "RWrist", "LShoulder", "Neck", "MidHip"], frames=4)
    names = names[:-1] + [hip_name]
    path = tmp_path / "c.trc"
    path.write_text(fx.trc_text(names, pts, units="m"))
    seq = read_trc(path)
    np.testing.assert_allclose(seq.positions("MidHip"), fx.world_body(4)[:, Keypoint.MidHip], atol=1e-9)
    assert not any("derived" in n for n in seq.source.notes)


def test_units_from_the_header_and_overrides(tmp_path):
    names, pts = _markers(ARM_AND_TORSO, frames=4)
    path = tmp_path / "cm.trc"
    path.write_text(fx.trc_text(names, pts * 100, units="cm", fps=120))
    seq = read_trc(path)
    np.testing.assert_allclose(seq.positions("RWrist"), fx.world_body(4)[:, Keypoint.RWrist], atol=1e-9)
    assert seq.fps == 120.0 and "units cm from the header" in seq.source.notes
    guessed = read_trc(path, units="auto", fps=60)
    assert guessed.fps == 60.0 and any("units decided as cm" in n for n in guessed.source.notes)
    with pytest.raises(
        DemoFormatError,
        match=r"right forearm 0.025 m.* with units mm \(given\) are not human.*"
        r"in cm they read as 0.3 m, 0.25 m, 0.36 m",
    ):
        read_trc(path, units="mm")
    path.write_text(fx.trc_text(names, pts, units="furlong"))
    with pytest.raises(DemoFormatError, match="header Units 'furlong' is not one of m, cm, mm, inch"):
        read_trc(path)


def test_z_up_files(tmp_path):
    names = ARM_AND_TORSO
    pts = fx.world_body(4)[:, [BODY25_NAMES.index(n) for n in names]]
    path = tmp_path / "z.trc"
    path.write_text(fx.trc_text(names, pts, units="m"))
    seq = read_trc(path)
    np.testing.assert_allclose(seq.positions("RElbow"), fx.world_body(4)[:, Keypoint.RElbow], atol=1e-9)
    assert any("up axis detected as z" in n for n in seq.source.notes)


def test_unknown_markers_are_refused_listing_them(tmp_path):
    _, pts = _markers(ARM_AND_TORSO, frames=3)
    path = tmp_path / "bad.trc"
    path.write_text(fx.trc_text([f"Marker{i}" for i in range(6)], pts))
    with pytest.raises(
        DemoFormatError,
        match=r"lack RShoulder, RElbow, RWrist, LShoulder, MidHip \(or RHip and LHip\).*"
        r"markers in the file: Marker0, Marker1, Marker2",
    ):
        read_trc(path)
    path.write_text(fx.trc_text(["RShoulder", "RElbow", "LShoulder", "RHip", "LHip", "Head"], pts))
    with pytest.raises(
        DemoFormatError,
        match=r"lack RWrist,.*markers in the file: RShoulder, RElbow, LShoulder, RHip, LHip, Head",
    ):
        read_trc(path)


def test_bad_values_name_line_frame_and_marker(tmp_path):
    names, pts = _markers(ARM_AND_TORSO, frames=4)
    text = fx.trc_text(names, pts).splitlines()
    row = text[8].split("\t")  # data row of frame 3
    row[2 + 3 * 2 + 1] = "abc"  # RWrist Y
    text[8] = "\t".join(row)
    path = tmp_path / "bad.trc"
    path.write_text("\n".join(text))
    with pytest.raises(
        DemoFormatError, match=r"bad.trc: line 9 \(frame 3\), column RWrist Y: 'abc' is not a number"
    ):
        read_trc(path)
    row[2 + 3 * 2 + 1] = "inf"
    text[8] = "\t".join(row)
    path.write_text("\n".join(text))
    with pytest.raises(
        DemoFormatError, match=r"bad.trc: line 9 \(frame 3\): keypoint RWrist has x, y, z, confidence = .*inf"
    ):
        read_trc(path)
    path.write_text("Frame#\tTime\n1\t0\n")
    with pytest.raises(DemoFormatError, match="not a TRC file"):
        read_trc(path)


def test_load_demo_reads_trc(tmp_path):
    path = write_trc(fx.synthetic_sequence(3), tmp_path / "d.TRC")
    assert load_demo(path).source.format == "trc"


def test_ten_thousand_frames_read_fast(tmp_path):
    names, pts = _markers(list(BODY25_NAMES), frames=10_000)
    path = tmp_path / "long.trc"
    path.write_text(fx.trc_text(names, pts))
    start = time.perf_counter()
    seq = read_trc(path)
    elapsed = time.perf_counter() - start
    assert seq.num_frames == 10_000
    np.testing.assert_allclose(
        seq.positions("RWrist")[-1], fx.world_body(10_000)[-1, Keypoint.RWrist], atol=1e-9
    )
    assert elapsed < 2.0, f"reading 10k TRC frames took {elapsed:.2f} s"
