"""BVH: parsing, forward kinematics against scipy rotations, naming schemes, units and errors."""

from __future__ import annotations

import time

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import Keypoint, load_demo, parse_bvh, read_bvh
from lerobot_xekbc.skeleton.bvh import forward_kinematics

MB_TRUTH = {
    "MidHip": "Hips",
    "Neck": "Neck",
    "RShoulder": "RightArm",
    "RElbow": "RightForeArm",
    "RWrist": "RightHand",
    "LShoulder": "LeftArm",
    "LElbow": "LeftForeArm",
    "LWrist": "LeftHand",
    "RHip": "RightUpLeg",
    "RKnee": "RightLeg",
    "RAnkle": "RightFoot",
    "RBigToe": "RightToeBase",
    "LHip": "LeftUpLeg",
    "LKnee": "LeftLeg",
    "LAnkle": "LeftFoot",
    "LBigToe": "LeftToeBase",
}


def _write(tmp_path, hierarchy, motion=None, name="demo.bvh"):
    motion = fx.bvh_motion() if motion is None else motion
    path = tmp_path / name
    path.write_text(fx.bvh_text(hierarchy, motion))
    return path, fx.bvh_positions(hierarchy, motion)


def test_channel_order_composes_first_listed_leftmost(tmp_path):
    text = """HIERARCHY
ROOT Root
{
  OFFSET 0 0 0
  CHANNELS 2 Zrotation Xrotation
  JOINT Child
  {
    OFFSET 0 0 1
    CHANNELS 3 Xposition Yposition Zposition
    End Site
    {
      OFFSET 0 0 1
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
90 90 0 0 0
90 90 0 2 0
"""
    motion = parse_bvh(text)
    assert motion.joint_names == ["Root", "Child"] and motion.frame_time == 0.5
    pos = forward_kinematics(motion)
    # R = Rz(90) Rx(90): (0, 0, 1) -> Rx -> (0, -1, 0) -> Rz -> (1, 0, 0); the reverse order would give (0, 0, 1)
    np.testing.assert_allclose(pos[0, 1], [1, 0, 0], atol=1e-12)
    # position channels add to OFFSET: (0, 2, 1) -> Rx(90) -> (0, -1, 2) -> Rz(90) -> (1, 0, 2)
    np.testing.assert_allclose(pos[1, 1], [1, 0, 2], atol=1e-12)


def test_motionbuilder_scheme_positions(tmp_path):
    path, truth = _write(tmp_path, fx.MB_HIERARCHY)
    seq = read_bvh(path)
    assert seq.fps == pytest.approx(fx.FPS) and seq.num_frames == fx.FRAMES
    for body, joint in MB_TRUTH.items():
        np.testing.assert_allclose(
            seq.positions(body), fx.world_from_bvh(truth[joint]), atol=1e-9, err_msg=body
        )
    assert seq.missing_mask()[:, [Keypoint.Nose, Keypoint.REye, Keypoint.RHeel, Keypoint.LSmallToe]].all()
    assert seq.confidence("RWrist").min() == 1.0
    notes = " | ".join(seq.source.notes)
    assert "MotionBuilder scheme (RightShoulder is the clavicle, RShoulder = RightArm)" in notes
    assert "without a BVH joint are missing: Nose" in notes
    # the arm really moves, and the shoulder is not the clavicle
    assert np.ptp(seq.positions("RWrist"), axis=0).max() > 0.1
    assert (
        np.linalg.norm(seq.positions("RShoulder") - fx.world_from_bvh(truth["RightShoulder"]), axis=1).min()
        > 0.1
    )


def test_3ds_max_scheme_reads_the_same_body(tmp_path):
    mb, _ = _write(tmp_path, fx.MB_HIERARCHY, name="mb.bvh")
    mx, truth = _write(tmp_path, fx.max_hierarchy(), name="max.bvh")
    seq, reference = read_bvh(mx), read_bvh(mb)
    np.testing.assert_allclose(seq.keypoints, reference.keypoints, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(
        seq.positions("RShoulder"), fx.world_from_bvh(truth["RightShoulder"]), atol=1e-9
    )
    assert any("3ds Max scheme (RightCollar is the clavicle" in n for n in seq.source.notes)


def test_units_scale_and_up(tmp_path):
    path, truth = _write(tmp_path, fx.MB_HIERARCHY)
    wrist_cm = truth["RightHand"]
    for units, scale in (
        ("m", 0.01),
        ("mm", 10.0),
        ("inch", 1 / 2.54),
    ):  # each scale makes the file centimetres again
        np.testing.assert_allclose(
            read_bvh(path, units=units, scale=scale).positions("RWrist"),
            fx.world_from_bvh(wrist_cm),
            atol=1e-9,
        )
        with pytest.raises(
            DemoFormatError,
            match=rf"with units {units} \(the units option\) are not human.*"
            r"in cm they read as 0.3 m, 0.25 m",
        ):
            read_bvh(path, units=units)
    np.testing.assert_allclose(
        read_bvh(path, scale=0.5).positions("RWrist"), fx.world_from_bvh(wrist_cm) * 0.5, atol=1e-12
    )
    auto = read_bvh(path, units="auto", up="auto", fps=50)
    np.testing.assert_allclose(auto.positions("RWrist"), fx.world_from_bvh(wrist_cm), atol=1e-9)
    assert auto.fps == 50.0 and any("units decided as cm" in n for n in auto.source.notes)
    z_up = read_bvh(path, up="z")
    np.testing.assert_allclose(z_up.positions("RWrist"), wrist_cm / 100, atol=1e-12)
    with pytest.raises(DemoFormatError, match="unknown units 'feet'"):
        read_bvh(path, units="feet")


def test_name_map_and_namespaced_names(tmp_path):
    rename = {
        "Hips": "j_root",
        "RightArm": "j_rs",
        "RightForeArm": "j_re",
        "RightHand": "j_rw",
        "LeftArm": "j_ls",
        "RightUpLeg": "j_rh",
        "LeftUpLeg": "j_lh",
    }
    hierarchy = [
        (rename.get(n, n + "_x"), rename.get(p, p + "_x") if p else None, o, c)
        for n, p, o, c in fx.MB_HIERARCHY
    ]
    path, truth = _write(tmp_path, hierarchy)
    with pytest.raises(
        DemoFormatError, match=r"match neither .*name_map=.*Joints in the file: j_root, Spine_x, Spine1_x"
    ):
        read_bvh(path)
    seq = read_bvh(
        path,
        name_map={
            "RShoulder": "j_rs",
            "RElbow": "j_re",
            "RWrist": "j_rw",
            "LShoulder": "j_ls",
            "RHip": "j_rh",
            "LHip": "j_lh",
        },
    )
    np.testing.assert_allclose(seq.positions("RElbow"), fx.world_from_bvh(truth["j_re"]), atol=1e-9)
    expected_hip = fx.world_from_bvh((truth["j_rh"] + truth["j_lh"]) / 2)
    np.testing.assert_allclose(seq.positions("MidHip"), expected_hip, atol=1e-9)
    notes = " | ".join(seq.source.notes)
    assert "MidHip derived as the mean of RHip and LHip" in notes and "Neck derived as the mean" in notes
    with pytest.raises(DemoFormatError, match="name_map maps RWrist to 'Hand', which is not a joint"):
        read_bvh(path, name_map={"RWrist": "Hand"})
    with pytest.raises(DemoFormatError, match="unknown BODY25 keypoint 'RightWrist'"):
        read_bvh(path, name_map={"RightWrist": "j_rw"})
    mixamo = [("mixamorig:" + n, "mixamorig:" + p if p else None, o, c) for n, p, o, c in fx.MB_HIERARCHY]
    path, truth = _write(tmp_path, mixamo, name="mixamo.bvh")
    np.testing.assert_allclose(
        read_bvh(path).positions("RWrist"), fx.world_from_bvh(truth["mixamorig:RightHand"]), atol=1e-9
    )


def test_missing_right_arm_joints_are_refused(tmp_path):
    hierarchy = [e for e in fx.MB_HIERARCHY if not e[0].startswith("RightHand")]
    keep, col = [], 0
    for name, _parent, _offset, channels in fx.MB_HIERARCHY:
        count = len(channels.split())
        if not name.startswith("RightHand"):
            keep += range(col, col + count)
        col += count
    path, _ = _write(tmp_path, hierarchy, fx.bvh_motion()[:, keep])
    with pytest.raises(DemoFormatError, match="match neither"):
        read_bvh(path)
    with pytest.raises(DemoFormatError, match=r"no BVH joint for RWrist.*joints in the file: Hips, Spine"):
        read_bvh(path, name_map={k: v for k, v in MB_TRUTH.items() if k != "RWrist"})


def test_malformed_files_name_the_line(tmp_path):
    path, _ = _write(tmp_path, fx.MB_HIERARCHY, fx.bvh_motion(3))
    text = path.read_text()
    width = fx.bvh_motion(1).shape[1]
    cases = [
        (text.replace("Frames: 3", "Frames: 4"), "'Frames: 4' but 3 motion rows follow"),
        (
            text.replace(
                "CHANNELS 3 Yrotation Zrotation Xrotation", "CHANNELS 3 Yrotation Zrotation Wrotation"
            ),
            "unknown channel 'Wrotation' for joint RightArm",
        ),
        (text.replace("MOTION", "NOTION"), "unexpected 'NOTION'"),
        ("MOTION\n", "not a BVH file"),
        (text.rstrip("\n") + " 1.0\n", rf"frame 2\): {width + 1} values, the HIERARCHY has {width} channels"),
    ]
    lines = text.splitlines()
    row = lines[-2].split()
    row[9] = "nan"  # a channel of the third joint (Spine1)
    cases.append(
        (
            "\n".join(lines[:-2] + [" ".join(row), lines[-1]]) + "\n",
            r"frame 1\): joint Spine1 channel Zrotation is nan",
        )
    )
    row[9] = "x1"
    cases.append(
        ("\n".join(lines[:-2] + [" ".join(row), lines[-1]]) + "\n", r"frame 1\): 'x1' is not a number")
    )
    for content, message in cases:
        path.write_text(content)
        with pytest.raises(DemoFormatError, match=message):
            read_bvh(path)


def test_tab_indented_files_and_empty_motion(tmp_path):
    path, truth = _write(tmp_path, fx.MB_HIERARCHY)
    text = path.read_text()
    head, motion = text.split("MOTION")
    path.write_text(
        head.replace("  ", "\t").replace("OFFSET ", "OFFSET\t").replace("JOINT ", "JOINT\t")
        + "MOTION"
        + motion
    )
    np.testing.assert_allclose(
        read_bvh(path).positions("RWrist"), fx.world_from_bvh(truth["RightHand"]), atol=1e-9
    )
    path.write_text(head + "MOTION\nFrames: 0\nFrame Time: 0.033333\n")
    with pytest.raises(DemoFormatError, match="'Frames: 0', the file holds no motion"):
        read_bvh(path)


def test_load_demo_reads_bvh_with_options(tmp_path):
    path, truth = _write(tmp_path, fx.MB_HIERARCHY)
    seq = load_demo(path, units="cm")
    assert seq.source.format == "bvh" and seq.source.options["units"] == "cm"
    np.testing.assert_allclose(seq.positions("RElbow"), fx.world_from_bvh(truth["RightForeArm"]), atol=1e-9)


def test_ten_thousand_frames_read_fast(tmp_path):
    path, truth = _write(tmp_path, fx.MB_HIERARCHY, fx.bvh_motion(10_000))
    start = time.perf_counter()
    seq = read_bvh(path)
    elapsed = time.perf_counter() - start
    np.testing.assert_allclose(
        seq.positions("RWrist")[-1], fx.world_from_bvh(truth["RightHand"][-1]), atol=1e-9
    )
    assert elapsed < 2.0, f"reading 10k BVH frames took {elapsed:.2f} s"


@pytest.mark.parametrize("units, per_cm", [("m", 0.01), ("cm", 1.0), ("inch", 1 / 2.54), ("mm", 10.0)])
def test_a_bvh_in_any_unit_reads_as_the_same_arm(tmp_path, units: str, per_cm: float) -> None:
    """BVH states no unit: the same take written in metres (CMU's converted clips), centimetres,
    inches or millimetres is read as the same human-sized arm, and the decision is noted."""
    hierarchy = [(n, p, tuple(per_cm * v for v in o), c) for n, p, o, c in fx.MB_HIERARCHY]
    motion = fx.bvh_motion(60)
    motion[:, :3] *= per_cm  # the root's position channels
    path = tmp_path / f"take_{units}.bvh"
    path.write_text(fx.bvh_text(hierarchy, motion))
    reference = tmp_path / "take_cm.bvh"
    reference.write_text(fx.bvh_text(fx.MB_HIERARCHY, fx.bvh_motion(60)))
    seq, truth = read_bvh(path), read_bvh(reference, units="cm")
    np.testing.assert_allclose(seq.positions("RWrist"), truth.positions("RWrist"), atol=1e-7)  # 6 decimals
    upper_arm = np.linalg.norm(seq.positions("RElbow") - seq.positions("RShoulder"), axis=1)
    assert 0.2 < np.median(upper_arm) < 0.4
    assert any(f"units decided as {units}" in note for note in seq.source.notes)


def test_a_bvh_that_is_human_sized_in_no_unit_is_refused(tmp_path) -> None:
    hierarchy = [(n, p, tuple(40.0 * v for v in o), c) for n, p, o, c in fx.MB_HIERARCHY]
    path = tmp_path / "giant.bvh"
    path.write_text(fx.bvh_text(hierarchy, fx.bvh_motion(10)))
    with pytest.raises(
        DemoFormatError, match=r"giant.bvh: median segment lengths .* human-sized in none of m, cm, mm, inch"
    ):
        read_bvh(path)
