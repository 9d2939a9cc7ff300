"""BODY25 constants, Body25Sequence, the torso frame, world-convention helpers and load_demo."""

from __future__ import annotations

import json

import numpy as np
import pytest
import skeleton_fixtures as fx
from scipy.spatial.transform import Rotation

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import (
    BODY25_NAMES,
    HAND_NAMES,
    SUPPORTED_FORMATS,
    Body25Sequence,
    Keypoint,
    Provenance,
    hand_index,
    hand_to_torso_frame,
    index,
    load_demo,
    to_torso_frame,
    torso_frames,
)
from lerobot_xekbc.skeleton.body25 import (
    UP_AXES,
    build_sequence,
    detect_up_axis,
    guess_units,
    missing_points,
    up_rotation,
)


def test_body25_order_matches_openpose():
    assert len(BODY25_NAMES) == 25
    expected = {
        0: "Nose",
        1: "Neck",
        2: "RShoulder",
        3: "RElbow",
        4: "RWrist",
        5: "LShoulder",
        8: "MidHip",
        9: "RHip",
        12: "LHip",
        15: "REye",
        18: "LEar",
        19: "LBigToe",
        21: "LHeel",
        22: "RBigToe",
        24: "RHeel",
    }
    assert {i: BODY25_NAMES[i] for i in expected} == expected
    assert Keypoint.RWrist == 4 and Keypoint.RHeel == 24 and Keypoint(8).name == "MidHip"


def test_index_accepts_names_members_and_indices():
    assert index("rwrist") == index("RWrist") == index(Keypoint.RWrist) == index(4) == 4
    with pytest.raises(DemoFormatError, match="unknown BODY25 keypoint 'RHand'.*RWrist"):
        index("RHand")
    with pytest.raises(DemoFormatError, match="out of range"):
        index(25)


def test_hand_names_follow_openpose():
    assert len(HAND_NAMES) == 21
    assert hand_index("Wrist") == 0 and hand_index("ThumbTip") == 4 and hand_index("IndexMCP") == 5
    assert hand_index("MiddleMCP") == 9 and hand_index("MiddleTip") == 12 and hand_index("PinkyTip") == 20


# --- Body25Sequence -----------------------------------------------------------------------------


def test_sequence_validates_shape_dtype_and_fps():
    good = fx.with_confidence(fx.world_body(3))
    with pytest.raises(DemoFormatError, match=r"shape \(T, 25, 4\).*\(3, 24, 4\)"):
        Body25Sequence(keypoints=good[:, :24], fps=30)
    with pytest.raises(DemoFormatError, match="numeric"):
        Body25Sequence(keypoints=good.astype(str), fps=30)
    with pytest.raises(DemoFormatError, match="fps"):
        Body25Sequence(keypoints=good, fps=0)
    with pytest.raises(DemoFormatError, match="hand_right has 2 frames but the body has 3"):
        Body25Sequence(keypoints=good, fps=30, hand_right=np.ones((2, 21, 4)))
    with pytest.raises(DemoFormatError, match="at least one frame"):
        Body25Sequence(keypoints=good[:0], fps=30)


def test_sequence_refuses_nan_with_confidence_and_normalises_missing():
    kp = fx.with_confidence(fx.world_body(3))
    kp[1, Keypoint.RElbow, 1] = np.nan
    with pytest.raises(DemoFormatError, match="frame 1: keypoint RElbow"):
        Body25Sequence(keypoints=kp, fps=30)
    kp[1, Keypoint.RElbow, 3] = 0.0  # NaN with confidence 0 is just missing
    kp[2, Keypoint.LHeel] = [0.0, 0.0, 0.0, 0.0]  # OpenPose-style zeros
    seq = Body25Sequence(keypoints=kp, fps=30)
    assert np.isnan(seq.keypoints[2, Keypoint.LHeel, :3]).all()
    assert seq.missing_mask()[[1, 2], [Keypoint.RElbow, Keypoint.LHeel]].all()
    assert seq.missing_mask().sum() == 2


def test_sequence_is_an_immutable_float64_copy():
    raw = np.ones((2, 25, 4), dtype=int)
    seq = Body25Sequence(keypoints=raw, fps=10)
    assert seq.keypoints.dtype == np.float64 and not seq.keypoints.flags.writeable
    raw[0, 0, 0] = 7
    assert seq.keypoints[0, 0, 0] == 1.0


def test_sequence_accessors():
    seq = fx.synthetic_sequence(6)
    assert seq.num_frames == 6
    np.testing.assert_allclose(seq.times, np.arange(6) / 30.0)
    np.testing.assert_array_equal(seq.positions("RWrist"), fx.world_body(6)[:, 4])
    np.testing.assert_array_equal(seq.positions(Keypoint.LShoulder), fx.world_body(6)[:, 5])
    np.testing.assert_array_equal(seq.confidence("neck"), np.full(6, 0.9))


def test_with_keypoints_and_slice_record_provenance():
    seq = fx.synthetic_sequence(10)
    moved = seq.keypoints.copy()
    moved[..., 0] += 1.0
    out = seq.with_keypoints(moved, note="shifted 1 m forward")
    assert out.source.notes[-1] == "shifted 1 m forward"
    np.testing.assert_array_equal(out.hand_right, seq.hand_right)
    np.testing.assert_array_equal(out.positions(0)[:, 0], seq.positions(0)[:, 0] + 1.0)
    part = seq.slice(2, 5)
    assert part.num_frames == 3 and part.hand_right.shape == (3, 21, 4)
    np.testing.assert_array_equal(part.keypoints, seq.keypoints[2:5])
    assert "frames 2..4 of 10" in part.source.notes[-1]
    with pytest.raises(DemoFormatError, match="empty"):
        seq.slice(5, 5)


def test_provenance_to_dict_is_json_ready():
    prov = Provenance(
        format="trc", files=["a.trc"], options={"units": None, "name_map": {"a": "b"}}, notes=["x"]
    )
    assert json.loads(json.dumps(prov.to_dict())) == {
        "format": "trc",
        "files": ["a.trc"],
        "options": {"units": None, "name_map": {"a": "b"}},
        "notes": ["x"],
    }
    assert prov.with_notes("y").notes == ("x", "y")


# --- torso frame --------------------------------------------------------------------------------


def test_torso_frame_of_a_yawed_translated_body():
    seq = fx.synthetic_sequence()
    frames = torso_frames(seq)
    assert frames.shape == (fx.FRAMES, 4, 4)
    np.testing.assert_allclose(
        frames[:, :3, :3], np.broadcast_to(fx.world_rotation(), (fx.FRAMES, 3, 3)), atol=1e-12
    )
    np.testing.assert_allclose(frames[:, :3, 3], fx.world_body()[:, Keypoint.RShoulder], atol=1e-12)
    np.testing.assert_array_equal(frames[:, 3], np.broadcast_to([0, 0, 0, 1.0], (fx.FRAMES, 4)))
    local = fx.body_local()
    expected = local - local[:, [Keypoint.RShoulder]]
    np.testing.assert_allclose(to_torso_frame(seq), expected, atol=1e-12)
    np.testing.assert_allclose(
        hand_to_torso_frame(seq), fx.hand_local() - local[:, [Keypoint.RShoulder]], atol=1e-12
    )
    # x forward, y left, z up: the nose is in front, LShoulder at +y, the neck above mid-hip
    torso = to_torso_frame(seq)
    assert (torso[:, Keypoint.Nose, 0] > 0).all() and (torso[:, Keypoint.LShoulder, 1] > 0).all()


def test_torso_frame_of_an_arbitrarily_rotated_body_with_a_leaning_neck():
    local = fx.body_local(5)
    local[:, Keypoint.Neck] += [0.03, 0.05, 0.0]  # neck not perpendicular to the shoulder line
    rot = Rotation.from_euler("zyx", [120, -30, 50], degrees=True).as_matrix()
    shift = np.array([-2.0, 3.0, 0.5])
    seq = Body25Sequence(keypoints=fx.with_confidence(local @ rot.T + shift), fps=30)
    frames = torso_frames(seq)
    y = np.array([0.0, 1.0, 0.0])
    up = local[0, Keypoint.Neck] - local[0, Keypoint.MidHip]
    z = up - up @ y * y
    z /= np.linalg.norm(z)
    x = np.cross(y, z)
    expected = rot @ np.stack([x, y, z], axis=1)
    for f in frames:
        np.testing.assert_allclose(f[:3, :3], expected, atol=1e-12)
        np.testing.assert_allclose(f[:3, :3].T @ f[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(f[:3, :3]) == pytest.approx(1.0)
    torso = to_torso_frame(seq)
    np.testing.assert_allclose(torso[:, Keypoint.RShoulder], 0.0, atol=1e-12)
    np.testing.assert_allclose(torso[:, Keypoint.LShoulder], [[0, 0.36, 0]] * 5, atol=1e-12)


def test_torso_frame_is_nan_where_a_torso_keypoint_is_missing():
    kp = fx.with_confidence(fx.world_body(4))
    kp[2, Keypoint.MidHip] = [np.nan, np.nan, np.nan, 0.0]
    seq = Body25Sequence(keypoints=kp, fps=30)
    frames = torso_frames(seq)
    assert np.isnan(frames[2]).all() and np.isfinite(frames[[0, 1, 3]]).all()
    assert np.isnan(to_torso_frame(seq)[2]).all()
    with pytest.raises(DemoFormatError, match="no hand keypoints"):
        hand_to_torso_frame(seq)


# --- world-convention helpers -------------------------------------------------------------------


@pytest.mark.parametrize("axis", UP_AXES)
def test_up_rotations_are_proper_and_send_up_to_z(axis):
    rot = up_rotation(axis)
    up = np.zeros(3)
    up["xyz".index(axis[-1])] = -1.0 if axis.startswith("-") else 1.0
    np.testing.assert_array_equal(rot @ up, [0, 0, 1])
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_array_equal(rot.T @ rot, np.eye(3))


def test_up_rotation_conventions_for_camera_and_opensim():
    # camera x right, y down, z forward -> world x = z, y = -x, z = -y
    np.testing.assert_array_equal(up_rotation("-y") @ [1, 2, 3], [3, -1, -2])
    # OpenSim x forward, y up, z right -> world (x, -z, y)
    np.testing.assert_array_equal(up_rotation("y") @ [1, 2, 3], [1, -3, 2])
    with pytest.raises(DemoFormatError, match="unknown up axis 'w'"):
        up_rotation("w")


def test_unit_guess_and_up_detection():
    kp = fx.with_confidence(fx.world_body(4))
    mm = kp.copy()
    mm[..., :3] *= 1000
    assert guess_units(mm, "f")[0] == "mm" and "shoulder width 360 file units" in guess_units(mm, "f")[1]
    assert guess_units(kp, "f")[0] == "m"
    inches = kp.copy()
    inches[..., :3] /= 0.0254
    assert guess_units(inches, "f")[0] == "inch"
    mm[..., :3] *= 10
    with pytest.raises(DemoFormatError, match="f: median segment lengths .*shoulder width 3600 .*in none of"):
        guess_units(mm, "f")
    cam = kp.copy()
    cam[..., :3] = fx.camera_from_world(kp[..., :3], 1.0)
    assert detect_up_axis(cam, "f")[0] == "-y"
    diagonal = np.ones(3) / np.sqrt(3)  # up along (1, 1, 1): no axis dominates
    tilt = Rotation.from_rotvec(np.cross([0, 0, 1], diagonal) / np.sqrt(2 / 3) * np.arccos(diagonal[2]))
    np.testing.assert_allclose(tilt.apply([0, 0, 1]), diagonal, atol=1e-12)
    lying = kp.copy()
    lying[..., :3] = tilt.apply(kp[..., :3].reshape(-1, 3)).reshape(kp[..., :3].shape)
    with pytest.raises(DemoFormatError, match="no dominant axis"):
        detect_up_axis(lying, "f")


def test_build_sequence_converts_and_records():
    kp = missing_points(2)
    kp[:, :, :3] = fx.camera_from_world(fx.world_body(2))
    kp[:, :, 3] = 1.0
    seq = build_sequence(kp, fps=25, units="auto", up="auto", fmt="x", files=["f"], options={"units": "auto"})
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(2), atol=1e-12)
    assert seq.source.format == "x" and seq.source.files == ("f",) and seq.fps == 25.0
    assert any("units decided as mm" in n for n in seq.source.notes)
    assert any("up axis detected as -y" in n for n in seq.source.notes)


# --- load_demo ----------------------------------------------------------------------------------


def test_load_demo_refuses_missing_paths_empty_folders_and_unknown_extensions(tmp_path):
    for path, message in [
        (tmp_path / "nope.trc", "nope.trc: no such file or folder"),
        (tmp_path, "the folder is empty"),
        (tmp_path / "demo.csv", "unsupported extension '.csv'"),
    ]:
        if path.suffix == ".csv":
            path.write_text("a,b\n")
        with pytest.raises(DemoFormatError, match=message) as info:
            load_demo(path)
        assert all(name in str(info.value) for name in SUPPORTED_FORMATS)


def test_load_demo_points_single_openpose_files_to_their_folder(tmp_path):
    path = tmp_path / "frames" / "video_000000000000_keypoints.json"
    path.parent.mkdir()
    path.write_text(json.dumps({"version": 1.3, "people": []}))
    with pytest.raises(DemoFormatError, match="single OpenPose frame file; pass the folder"):
        load_demo(path)
    other = tmp_path / "other.json"
    other.write_text("[1, 2]")
    with pytest.raises(DemoFormatError, match="neither Azure Kinect"):
        load_demo(other)


def test_load_demo_dispatches_and_checks_options(tmp_path):
    from lerobot_xekbc.skeleton import write_trc

    path = write_trc(fx.synthetic_sequence(4), tmp_path / "demo.trc")
    seq = load_demo(path, up="y")
    assert seq.source.format == "trc"
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(4), atol=1e-12)
    with pytest.raises(
        DemoFormatError, match="trc reader does not take option.*person.*accepts units, up, fps"
    ):
        load_demo(path, person=1)
    with pytest.raises(DemoFormatError, match="unknown format 'c3d'"):
        load_demo(path, format="c3d")
