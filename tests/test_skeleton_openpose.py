"""OpenPose 3D folders: positions against the synthetic ground truth, models, people, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import (
    BODY25_NAMES,
    Keypoint,
    load_demo,
    read_openpose_folder,
    write_openpose_folder,
)
from lerobot_xekbc.skeleton.openpose import BODY_25B_NAMES, COCO_NAMES, natural_key


def _cam(points_m: np.ndarray, conf: float = 0.9) -> np.ndarray:
    return fx.with_confidence(fx.camera_from_world(points_m), conf)


def test_camera_frame_millimetres_become_world_metres(tmp_path):
    seq = read_openpose_folder(fx.openpose_camera_folder(tmp_path / "op"))
    assert seq.num_frames == fx.FRAMES and seq.fps == 30.0 and seq.source.format == "openpose"
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(), atol=1e-9)
    np.testing.assert_allclose(seq.keypoints[..., 3], 0.9)
    np.testing.assert_allclose(seq.hand_right[..., :3], fx.world_hand(), atol=1e-9)
    notes = " | ".join(seq.source.notes)
    assert "units decided as mm from the median segment lengths" in notes and "shoulder width 360" in notes
    assert "up axis detected as -y" in notes and "BODY_25" in notes and "carry no frame rate" in notes
    assert seq.source.files == (str(tmp_path / "op"),)


def test_explicit_units_up_and_fps(tmp_path):
    seq = read_openpose_folder(
        fx.openpose_camera_folder(tmp_path / "op", hand=False), units="mm", up="-y", fps=60
    )
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(), atol=1e-9)
    assert seq.fps == 60.0 and seq.hand_right is None
    assert not any("guessed" in n or "detected as -y" in n for n in seq.source.notes)
    with pytest.raises(
        DemoFormatError,
        match=r"right upper arm 300 m.* with units m \(given\) are not human.*in mm they read as 0.3 m",
    ):
        read_openpose_folder(tmp_path / "op", units="m", up="-y")


def test_frames_follow_the_number_in_the_name_not_the_lexical_order(tmp_path):
    body = _cam(fx.world_body(12))
    folder = tmp_path / "op"
    folder.mkdir()
    for i in range(12):  # unpadded numbers: lexical order would put 10 and 11 before 2
        (folder / f"take_{i}_keypoints.json").write_text(
            json.dumps({"people": [fx.openpose_person(body[i])]})
        )
    seq = read_openpose_folder(folder)
    np.testing.assert_allclose(seq.positions("RWrist"), fx.world_body(12)[:, Keypoint.RWrist], atol=1e-9)
    assert sorted(["a_10", "a_2", "a_1"], key=natural_key) == ["a_1", "a_2", "a_10"]


def test_empty_people_and_absent_frame_numbers_are_missing_frames(tmp_path):
    body = _cam(fx.world_body(6))
    people = [[fx.openpose_person(body[i])] for i in range(6)]
    people[2] = []
    fx.write_openpose_frames(tmp_path / "op", people[:4] + people[5:], numbers=[0, 1, 2, 3, 5])
    seq = read_openpose_folder(tmp_path / "op", units="mm", up="-y")
    assert seq.num_frames == 6
    assert seq.missing_mask()[[2, 4]].all() and not seq.missing_mask()[[0, 1, 3, 5]].any()
    np.testing.assert_allclose(seq.keypoints[5, :, :3], fx.world_body(6)[5], atol=1e-9)
    assert any("1 frame numbers absent" in n for n in seq.source.notes)


def test_write_then_read_round_trip_writes_missing_as_zeros(tmp_path):
    seq = fx.synthetic_sequence(8)
    kp = np.array(seq.keypoints)
    kp[3, Keypoint.LHeel] = [np.nan, np.nan, np.nan, 0.0]
    seq = seq.with_keypoints(kp)
    paths = write_openpose_folder(seq, tmp_path / "op", prefix="demo", units="mm")
    assert paths[3].name == "demo_000000000003_keypoints.json"
    doc = json.loads(paths[3].read_text())
    assert doc["people"][0]["pose_keypoints_3d"][4 * Keypoint.LHeel : 4 * Keypoint.LHeel + 4] == [0, 0, 0, 0]
    assert (
        len(doc["people"][0]["pose_keypoints_3d"]) == 100
        and len(doc["people"][0]["hand_right_keypoints_3d"]) == 84
    )
    back = read_openpose_folder(tmp_path / "op")
    np.testing.assert_allclose(back.keypoints, seq.keypoints, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(back.hand_right, seq.hand_right, atol=1e-9)
    write_openpose_folder(seq, tmp_path / "m", units="m", up="-y")
    back = load_demo(tmp_path / "m")
    np.testing.assert_allclose(back.keypoints, seq.keypoints, atol=1e-9, equal_nan=True)
    assert any("up axis detected as -y" in n for n in back.source.notes)
    with pytest.raises(DemoFormatError, match="already holds other keypoint files"):
        write_openpose_folder(seq, tmp_path / "m", prefix="other")


def test_two_d_only_folders_are_refused(tmp_path):
    person = fx.openpose_person(None, pose_2d=np.tile([[320.0, 240.0, 0.8]], (25, 1)))
    assert len(person["pose_keypoints_2d"]) == 75 and person["pose_keypoints_3d"] == []
    fx.write_openpose_frames(tmp_path / "op", [[person]] * 3)
    with pytest.raises(
        DemoFormatError,
        match=r"only 2D keypoints \(pose_keypoints_2d\); 3D keypoints \(pose_keypoints_3d.*--3d",
    ):
        read_openpose_folder(tmp_path / "op")
    fx.write_openpose_frames(tmp_path / "nobody", [[]] * 3)
    with pytest.raises(DemoFormatError, match="nobody was detected in any of the 3 files"):
        read_openpose_folder(tmp_path / "nobody")


def _two_people_folder(tmp_path):
    big = _cam(fx.world_body(5))
    small_world = (fx.world_body(5) - fx.WORLD_TRANSLATION) * 0.6 + [0.0, 2.0, 0.0]
    small = _cam(small_world)
    frames = [
        [fx.openpose_person(small[i], person_id=4), fx.openpose_person(big[i], person_id=9)] for i in range(5)
    ]
    frames[1] = frames[1][1:]  # person 4 leaves for a frame
    fx.write_openpose_frames(tmp_path / "op", frames)
    return tmp_path / "op", small_world


def test_person_selection(tmp_path):
    folder, small_world = _two_people_folder(tmp_path)
    largest = read_openpose_folder(folder, units="mm", up="-y")
    np.testing.assert_allclose(largest.keypoints[..., :3], fx.world_body(5), atol=1e-9)
    assert any("several people" in n for n in largest.source.notes)
    small = read_openpose_folder(folder, person=4, units="mm", up="-y")
    assert small.missing_mask()[1].all()
    np.testing.assert_allclose(small.keypoints[[0, 2, 3, 4], :, :3], small_world[[0, 2, 3, 4]], atol=1e-9)
    with pytest.raises(
        DemoFormatError, match=r"person_id 5 does not occur in any of the 5 files; ids present: \[4, 9\]"
    ):
        read_openpose_folder(folder, person=5)
    with pytest.raises(DemoFormatError, match="person must be 'largest' or an integer"):
        read_openpose_folder(folder, person="biggest")


def _named_points(names: tuple[str, ...], extra: dict[str, np.ndarray] | None = None) -> np.ndarray:
    world = fx.world_body()
    cols = [world[:, BODY25_NAMES.index(n)] if n in BODY25_NAMES else extra[n] for n in names]
    return _cam(np.stack(cols, axis=1))


def test_body_25b_is_detected_by_geometry_and_mapped(tmp_path):
    neck = fx.world_body()[:, Keypoint.Neck]
    extra = {"UpperNeck": neck + [0, 0, 0.08], "HeadTop": neck + [0, 0, 0.28]}
    raw = _named_points(BODY_25B_NAMES, extra)
    fx.write_openpose_frames(tmp_path / "op", [[fx.openpose_person(raw[i])] for i in range(fx.FRAMES)])
    seq = read_openpose_folder(tmp_path / "op")
    np.testing.assert_allclose(seq.keypoints[..., :3], fx.world_body(), atol=1e-9)  # Neck/MidHip derived
    notes = " | ".join(seq.source.notes)
    assert (
        "model detected as BODY_25B" in notes
        and "Neck derived as the mean of RShoulder and LShoulder" in notes
    )
    assert "MidHip derived as the mean of RHip and LHip" in notes and "UpperNeck and HeadTop dropped" in notes
    given = read_openpose_folder(tmp_path / "op", model="BODY_25B")
    np.testing.assert_allclose(given.keypoints, seq.keypoints, atol=1e-12)


def test_ambiguous_25_keypoint_geometry_is_refused(tmp_path):
    rng = np.random.default_rng(3)
    raw = np.concatenate([rng.uniform(-800, 800, (4, 25, 3)), np.full((4, 25, 1), 0.7)], axis=2)
    fx.write_openpose_frames(tmp_path / "op", [[fx.openpose_person(r)] for r in raw])
    with pytest.raises(
        DemoFormatError, match="neither BODY_25 .* nor BODY_25B .*pass model='BODY_25' or model='BODY_25B'"
    ):
        read_openpose_folder(tmp_path / "op")
    with pytest.raises(
        DemoFormatError, match=r"do not form a human skeleton as BODY_25 \(given\): .*, nor as BODY_25B$"
    ):
        read_openpose_folder(tmp_path / "op", model="BODY_25", units="mm", up="z")
    body = _cam(fx.world_body(4))
    body[:, [Keypoint.Neck, Keypoint.MidHip]] = (
        0.0  # a human whose Neck and MidHip are never seen: no residual to go by
    )
    fx.write_openpose_frames(tmp_path / "human", [[fx.openpose_person(b)] for b in body])
    with pytest.raises(DemoFormatError, match="neither BODY_25"):
        read_openpose_folder(tmp_path / "human")
    seq = read_openpose_folder(tmp_path / "human", model="BODY_25", units="mm", up="-y")
    np.testing.assert_allclose(seq.positions("RWrist"), fx.world_body(4)[:, Keypoint.RWrist], atol=1e-9)


def test_coco_18_is_mapped_with_derived_mid_hip(tmp_path):
    raw = _named_points(COCO_NAMES)
    fx.write_openpose_frames(tmp_path / "op", [[fx.openpose_person(raw[i])] for i in range(fx.FRAMES)])
    seq = read_openpose_folder(tmp_path / "op")
    have = [i for i, n in enumerate(BODY25_NAMES) if n in COCO_NAMES or n == "MidHip"]
    feet = [Keypoint[n] for n in ("LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel")]
    np.testing.assert_allclose(seq.keypoints[:, have, :3], fx.world_body()[:, have], atol=1e-9)
    assert seq.missing_mask()[:, feet].all() and not seq.missing_mask()[:, have].any()
    notes = " | ".join(seq.source.notes)
    assert "COCO" in notes and "MidHip derived as the mean of RHip and LHip" in notes and "feet" in notes
    with pytest.raises(DemoFormatError, match="model='BODY_25' has 25 keypoints but the files hold 18"):
        read_openpose_folder(tmp_path / "op", model="BODY_25")


def test_other_keypoint_counts_are_refused(tmp_path):
    fx.write_openpose_frames(tmp_path / "op", [[fx.openpose_person(np.ones((15, 4)))]])
    with pytest.raises(DemoFormatError, match="15 keypoints per person; supported are 25 .* and 18"):
        read_openpose_folder(tmp_path / "op")
    with pytest.raises(DemoFormatError, match="unknown OpenPose model 'MPI'"):
        read_openpose_folder(tmp_path / "op", model="MPI")


def test_keypoint_count_must_not_change_between_files(tmp_path):
    body = _cam(fx.world_body(2))
    fx.write_openpose_frames(
        tmp_path / "op", [[fx.openpose_person(body[0])], [fx.openpose_person(body[1][:18])]]
    )
    with pytest.raises(
        DemoFormatError, match="changes between files.*25 in video_000000000000.*18 in video_000000000001"
    ):
        read_openpose_folder(tmp_path / "op")


def test_nan_with_confidence_names_the_file_and_keypoint(tmp_path):
    body = _cam(fx.world_body(3))
    frames = [[fx.openpose_person(body[i])] for i in range(3)]
    frames[1][0]["pose_keypoints_3d"][4 * 4] = float("nan")  # RWrist x, score 0.9
    frames[2][0]["pose_keypoints_3d"][4 * 7 : 4 * 7 + 4] = [float("nan")] * 3 + [0.0]  # LWrist missing: fine
    fx.write_openpose_frames(tmp_path / "op", frames)
    with pytest.raises(
        DemoFormatError,
        match=r"video_000000000001_keypoints.json: people\[0\].pose_keypoints_3d: keypoint 4 \(RWrist",
    ):
        read_openpose_folder(tmp_path / "op")
    frames[1][0]["pose_keypoints_3d"][4 * 4] = 1.0
    fx.write_openpose_frames(tmp_path / "op", frames)
    assert read_openpose_folder(tmp_path / "op").missing_mask()[2, Keypoint.LWrist]


def test_malformed_files_are_named(tmp_path):
    folder = tmp_path / "op"
    fx.write_openpose_frames(folder, [[fx.openpose_person(np.ones((25, 4)))]] * 2)
    (folder / "video_000000000001_keypoints.json").write_text("{not json")
    with pytest.raises(
        DemoFormatError, match="video_000000000001_keypoints.json: not a readable OpenPose JSON"
    ):
        read_openpose_folder(folder)
    (folder / "video_000000000001_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_3d": [1, 2, 3]}]})
    )
    with pytest.raises(
        DemoFormatError, match=r"people\[0\].pose_keypoints_3d has 3 numbers, not a multiple of 4"
    ):
        read_openpose_folder(folder)
    (folder / "video_000000000001_keypoints.json").write_text(json.dumps({"version": 1.3}))
    with pytest.raises(DemoFormatError, match="field 'people'"):
        read_openpose_folder(folder)
    with pytest.raises(DemoFormatError, match="no \\*_keypoints.json files"):
        read_openpose_folder(tmp_path)
