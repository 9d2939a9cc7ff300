"""``xekbc demo-info`` and ``xekbc make-demo`` on the bundled demo and on a file of each format."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rrd_tools import column_values, entity_frames
from skeleton_fixtures import MB_HIERARCHY, azure_document, bvh_motion, bvh_text, synthetic_sequence

from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.skeleton import load_demo, write_trc


def xekbc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lerobot_xekbc.cli.main", *args], capture_output=True, text=True
    )


def test_demo_info_on_the_bundled_demo_writes_a_recording(tmp_path: Path) -> None:
    rrd = tmp_path / "demo.rrd"
    result = xekbc("demo-info", str(bundled_demo()), "--json", "--rrd", str(rrd))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["frames"] == 300 and summary["fps"] == 30.0
    assert summary["missing_keypoints"] > 0
    assert 0.29 < summary["upper_arm_m"] < 0.34 and 0.22 < summary["forearm_m"] < 0.27
    low, high = summary["elbow_flexion_deg"]
    assert 20 < low < high < 100
    frames = entity_frames(rrd)
    for entity in (
        "/world/human/skeleton/keypoints",
        "/world/human/skeleton/bones",
        "/world/human/arm_model",
        "/plots/human/q/elbow_yaw",
        "/plots/human/elbow_flexion/keypoints",
    ):
        assert entity in frames, entity
        np.testing.assert_array_equal(frames[entity], np.arange(300))
    assert "/world/human/wrist_trail" in frames
    flexion = np.array(column_values(rrd, "/plots/human/q/elbow_yaw", "Scalars:scalars")).ravel()
    assert np.degrees(0) < flexion.min() and flexion.max() == pytest.approx(high, abs=0.01)


def _format_files(tmp_path: Path) -> dict[str, Path]:
    sequence = synthetic_sequence(hand=False)
    trc = write_trc(sequence, tmp_path / "arm.trc", units="mm", up="y")
    bvh = tmp_path / "arm.bvh"
    bvh.write_text(bvh_text(MB_HIERARCHY, bvh_motion()))
    kinect = tmp_path / "arm_kinect.json"
    kinect.write_text(json.dumps(azure_document()))
    made = tmp_path / "made"
    assert xekbc("make-demo", str(made), "--frames", "40", "--dropped", "0").returncode == 0
    return {"openpose": made, "trc": trc, "bvh": bvh, "azure_kinect": kinect}


def test_demo_info_reads_a_file_of_each_format(tmp_path: Path) -> None:
    for fmt, path in _format_files(tmp_path).items():
        result = xekbc("demo-info", str(path), "--json", "--smooth", "0")
        assert result.returncode == 0, (fmt, result.stderr)
        summary = json.loads(result.stdout)
        assert summary["format"] == fmt
        reference = load_demo(path)
        assert summary["frames"] == reference.num_frames
        upper = np.linalg.norm(reference.positions("RElbow") - reference.positions("RShoulder"), axis=1)
        assert summary["upper_arm_m"] == pytest.approx(float(np.nanmedian(upper)), abs=1e-6)
        text = xekbc("demo-info", str(path))
        assert text.returncode == 0 and "arm angles" in text.stdout


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p / "missing", "no such file or folder"),
        (lambda p: (p / "x.txt").write_text("hello") and p / "x.txt", "x.txt"),
        (lambda p: p, "the folder is empty"),
        (
            lambda p: (
                (p / "a_keypoints.json").write_text(
                    json.dumps({"people": [{"pose_keypoints_2d": [1.0, 2.0, 0.9] * 25}]})
                )
                and p
            ),
            "3D keypoints (pose_keypoints_3d",
        ),
    ],
)
def test_demo_info_refuses_unusable_input_on_stderr(tmp_path: Path, make, message: str) -> None:  # noqa: ANN001
    result = xekbc("demo-info", str(make(tmp_path)))
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr


def test_make_demo_is_deterministic_and_reproduces_the_bundled_demo(tmp_path: Path) -> None:
    out = tmp_path / "circle"
    result = xekbc(
        "make-demo",
        str(out),
        "--motion",
        "circle",
        "--frames",
        "300",
        "--fps",
        "30",
        "--laps",
        "2",
        "--seed",
        "0",
        "--decimals",
        "3",
    )
    assert result.returncode == 0, result.stderr
    bundled = sorted(bundled_demo().glob("*_keypoints.json"))
    made = sorted(out.glob("*_keypoints.json"))
    assert [p.name for p in made] == [p.name for p in bundled]
    assert all(a.read_bytes() == b.read_bytes() for a, b in zip(made, bundled, strict=True))
    again = xekbc("make-demo", str(out))
    assert again.returncode == 2 and "already exists" in again.stderr


@pytest.mark.parametrize("motion", ["line", "figure8"])
def test_make_demo_other_motions_and_truth(tmp_path: Path, motion: str) -> None:
    out, truth = tmp_path / f"{motion}.trc", tmp_path / "truth.json"
    result = xekbc(
        "make-demo",
        str(out),
        "--motion",
        motion,
        "--format",
        "trc",
        "--frames",
        "60",
        "--jitter",
        "0",
        "--dropped",
        "0",
        "--truth",
        str(truth),
    )
    assert result.returncode == 0, result.stderr
    info = json.loads(xekbc("demo-info", str(out), "--json", "--smooth", "0").stdout)
    q_true = np.array(json.loads(truth.read_text())["q"])
    for j, name in enumerate(info["joint_names"]):
        low, high = info["joint_range_deg"][name]
        assert low == pytest.approx(np.degrees(q_true[:, j].min()), abs=1e-3)
        assert high == pytest.approx(np.degrees(q_true[:, j].max()), abs=1e-3)
