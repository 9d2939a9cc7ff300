"""Multi-view triangulation on a synthetic rig: the bundled demo's 3D keypoints projected with OpenCV
into four distorted cameras with pixel noise, a spectator, dropped detections and one camera's wrong
wrist; the demonstrator is recovered within a few millimetres and the wrong view dropped."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig_fixtures import (
    MISSED_CAMERA,
    MISSED_FRAMES,
    RWRIST,
    WRONG_CAMERA,
    WRONG_FRAMES,
    build_scene,
    look_at,
    make_rig,
    write_camera_folder,
    write_toml,
)

from lerobot_xekbc.cli.main import main
from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import BODY25_NAMES, load_demo
from lerobot_xekbc.skeleton.calibration import Camera, read_calibration
from lerobot_xekbc.skeleton.multiview import TriangulationOptions, triangulate_views
from lerobot_xekbc.skeleton.openpose import BODY_25B_NAMES, COCO_NAMES
from lerobot_xekbc.skeleton.openpose2d import frame_number
from lerobot_xekbc.skeleton.triangulation import dlt, project, reprojection_errors, triangulate, undistort

# 1 px noise at about 3.2 m with f = 1100 px: about 3 mm per view
MEDIAN_ERROR_M = 0.006
P99_ERROR_M = 0.02


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("rig")
    scene = build_scene(root)
    write_toml(root / "calibration.toml", scene.cams)
    return scene, root / "calibration.toml"


@pytest.fixture(scope="module")
def capture(scene):
    sc, calibration = scene
    return triangulate_views(sc.folders, calibration, TriangulationOptions(offsets=sc.offsets))


def _errors(seq_points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.linalg.norm(seq_points[..., :3] - truth, axis=-1)


def test_the_demonstrator_is_recovered_within_millimetres(scene, capture) -> None:
    sc, _ = scene
    err = _errors(capture.sequence.keypoints, sc.truth)
    known = np.isfinite(sc.truth[..., 0])
    solved = np.isfinite(err)
    assert solved[known].mean() > 0.99  # 3% of 2D keypoints dropped at random, 3-4 views each
    assert np.nanmedian(err) < MEDIAN_ERROR_M
    assert np.nanpercentile(err, 99) < P99_ERROR_M
    assert capture.sequence.num_frames == sc.truth.shape[0]
    assert capture.report["frames_dropped"]["count"] == 0


def test_the_spectator_is_not_chosen_and_is_tracked_apart(capture) -> None:
    person = capture.report["person"]
    assert len(person["tracks"]) == 2
    chosen = next(t for t in person["tracks"] if t["id"] == person["chosen"])
    other = next(t for t in person["tracks"] if t["id"] != person["chosen"])
    assert chosen["camera_detections"] > other["camera_detections"]
    assert chosen["frames_present"] == capture.sequence.num_frames


def test_the_wrong_view_is_dropped_and_the_wrist_stays_right(scene, capture) -> None:
    sc, _ = scene
    frames = list(WRONG_FRAMES)
    assert capture.dropped[frames, RWRIST, WRONG_CAMERA].all()
    assert not capture.used[frames, RWRIST, WRONG_CAMERA].any()
    wrist_err = _errors(capture.sequence.keypoints[frames, RWRIST], sc.truth[frames, RWRIST])
    assert np.nanmax(wrist_err) < P99_ERROR_M
    camera = capture.report["cameras"][WRONG_CAMERA]
    assert camera["points_dropped_as_outliers"] >= len(frames)
    assert camera["error_px_dropped"]["median"] > 60  # the planted 90 px
    assert all(c["error_px_used"]["median"] < 2 for c in capture.report["cameras"])


def test_a_camera_missing_the_demonstrator_is_left_out_of_those_frames(capture) -> None:
    frames = list(MISSED_FRAMES)
    assert not capture.used[frames, :, MISSED_CAMERA].any()
    assert capture.used[frames].sum(-1).max() == 3
    assert (capture.sequence.keypoints[frames, :, 3] > 0).mean() > 0.95


def test_without_the_offset_the_last_camera_shares_no_frame(scene) -> None:
    sc, calibration = scene
    with pytest.raises(
        DemoFormatError, match=r"cam04: frames 100\.\.147 \(offset 0\) share no frame.*--offsets"
    ):
        triangulate_views(sc.folders, calibration)


def test_per_keypoint_and_frame_views_and_errors_are_kept(capture) -> None:
    report = capture.report
    assert report["keypoints"]["RWrist"]["mean_views"] > 2.5
    per_frame = report["per_frame"]
    assert len(per_frame["error_px"]) == capture.sequence.num_frames
    mask = np.array(per_frame["views_bitmask"])
    assert (mask[list(WRONG_FRAMES), RWRIST] & (1 << WRONG_CAMERA) == 0).all()
    np.testing.assert_allclose(
        np.array(per_frame["error_px"]), np.round(np.nan_to_num(capture.error_px, nan=-1), 2)
    )


def test_frame_numbers_from_openpose_and_other_names() -> None:
    assert frame_number(Path("video_000000000042_keypoints.json")) == 42
    assert frame_number(Path("cam01_run2_000000000007_keypoints.json")) == 7
    assert frame_number(Path("cam01.0042.json")) == 42
    assert frame_number(Path("cam.json")) is None


def _body25b(points: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            points[:, BODY25_NAMES.index(n)] if n in BODY25_NAMES else np.full(points[:, 0].shape, np.nan)
            for n in BODY_25B_NAMES
        ],
        axis=1,
    )


def _coco(points: np.ndarray) -> np.ndarray:
    return np.stack([points[:, BODY25_NAMES.index(n)] for n in COCO_NAMES], axis=1)


@pytest.mark.parametrize(
    ("body_map", "model", "says"),
    [(_body25b, "BODY_25B", "HeadTop dropped"), (_coco, "COCO", "feet (toes, heels) missing")],
)
def test_other_models_are_mapped_to_body25_order(tmp_path: Path, body_map, model: str, says: str) -> None:
    sc = build_scene(tmp_path, frames=20, cameras=3, body_map=body_map)
    write_toml(tmp_path / "calibration.toml", sc.cams)
    cap = triangulate_views(
        sc.folders, tmp_path / "calibration.toml", TriangulationOptions(offsets=sc.offsets)
    )
    assert cap.report["model"] == model
    assert any(says in note for note in cap.sequence.source.notes)
    arm = [BODY25_NAMES.index(n) for n in ("RShoulder", "RElbow", "RWrist", "LShoulder")]
    err = _errors(cap.sequence.keypoints[:, arm], sc.truth[:, arm])
    assert np.nanmedian(err) < MEDIAN_ERROR_M
    if model == "COCO":
        assert (cap.sequence.keypoints[:, BODY25_NAMES.index("RHeel"), 3] == 0).all()
    neck = cap.sequence.keypoints[:, BODY25_NAMES.index("Neck"), :3]
    if model == "BODY_25B":  # BODY_25B has no Neck: derived from the shoulders
        np.testing.assert_allclose(neck, cap.sequence.keypoints[:, [2, 5], :3].mean(axis=1), atol=1e-9)
    else:
        assert np.nanmedian(_errors(neck, sc.truth[:, 1])) < MEDIAN_ERROR_M


def test_the_right_hand_is_triangulated(tmp_path: Path) -> None:
    sc = build_scene(tmp_path, frames=20, cameras=3, hand=True)
    write_toml(tmp_path / "calibration.toml", sc.cams)
    cap = triangulate_views(
        sc.folders, tmp_path / "calibration.toml", TriangulationOptions(offsets=sc.offsets)
    )
    hand = cap.sequence.hand_right
    assert hand is not None
    err = _errors(hand, sc.hand_truth)
    assert np.isfinite(err).mean() > 0.95
    assert np.nanmedian(err) < MEDIAN_ERROR_M


def test_a_fisheye_camera_is_undistorted_with_the_fisheye_model(tmp_path: Path) -> None:
    sc = build_scene(tmp_path, frames=12, cameras=3, fisheye=(1,))
    write_toml(tmp_path / "calibration.toml", sc.cams)
    rig = read_calibration(tmp_path / "calibration.toml")
    assert [c.fisheye for c in rig.cameras] == [False, True, False]
    cap = triangulate_views(sc.folders, rig, TriangulationOptions(offsets=sc.offsets))
    assert np.nanmedian(_errors(cap.sequence.keypoints, sc.truth)) < MEDIAN_ERROR_M
    assert cap.report["cameras"][1]["error_px_used"]["median"] < 2


def test_the_demonstrator_lost_for_some_frames_is_reported(tmp_path: Path) -> None:
    truth = load_demo(Path(__file__).resolve().parents[1] / "lerobot_xekbc/skeleton/demos/circle").keypoints[
        :30, :, :3
    ]
    cams = make_rig(np.nanmean(truth.reshape(-1, 3), axis=0), 2)
    rng = np.random.default_rng(0)
    from rig_fixtures import detections

    for c, cam in enumerate(cams):
        body = detections(cam, truth, rng, drop=0.0)
        people = [[] if 12 <= t < 16 and c == 0 else [{"body": body[t]}] for t in range(30)]
        write_camera_folder(tmp_path / cam.name, people)
    write_toml(tmp_path / "calibration.toml", cams)
    cap = triangulate_views([tmp_path / c.name for c in cams], tmp_path / "calibration.toml")
    assert cap.report["frames_dropped"]["demonstrator_lost"] == [[12, 15]]
    assert (cap.sequence.keypoints[12:16, :, 3] == 0).all()
    assert any("not seen by two consistent views in 4 frames" in n for n in cap.sequence.source.notes)
    assert len(cap.report["person"]["tracks"]) == 1  # picked up again as the same person


def test_cli_triangulate_end_to_end_and_demo_info_reads_the_output(scene, tmp_path: Path, capsys) -> None:
    sc, calibration = scene
    out = tmp_path / "out"
    offsets = ",".join(map(str, sc.offsets))
    args = ["triangulate", *map(str, sc.folders), "--calibration", str(calibration), "--out", str(out)]
    assert main([*args, "--offsets", offsets]) == 0
    printed = capsys.readouterr().out
    assert "demonstrator: the person with the most camera detections" in printed
    report = json.loads((out / "triangulation_report.json").read_text())
    assert report["frames"] == sc.truth.shape[0]
    assert len(list(out.glob("*_keypoints.json"))) == sc.truth.shape[0]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # nothing left staged
    assert main(["demo-info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    truth_seq = load_demo(Path(__file__).resolve().parents[1] / "lerobot_xekbc/skeleton/demos/circle")
    upper = np.nanmedian(
        np.linalg.norm(truth_seq.keypoints[:48, 3, :3] - truth_seq.keypoints[:48, 2, :3], axis=1)
    )
    assert info["frames"] == sc.truth.shape[0]
    assert info["upper_arm_m"] == pytest.approx(upper, abs=0.01)
    assert main([*args, "--offsets", offsets]) == 0  # an earlier output is replaced
    capsys.readouterr()


def test_cli_refuses_a_single_view_and_says_what_to_add(scene, tmp_path: Path, capsys) -> None:
    sc, calibration = scene
    code = main(
        ["triangulate", str(sc.folders[0]), "--calibration", str(calibration), "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "one camera folder gives no depth; add a second calibrated camera" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_cli_refuses_an_out_folder_holding_other_files(scene, tmp_path: Path, capsys) -> None:
    sc, calibration = scene
    (tmp_path / "keep.txt").write_text("x")
    args = ["triangulate", *map(str, sc.folders), "--calibration", str(calibration), "--out", str(tmp_path)]
    assert main(args) == 2
    assert "is not an earlier triangulation output" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").exists()


def test_the_2d_reader_points_to_triangulate(scene) -> None:
    sc, _ = scene
    with pytest.raises(DemoFormatError, match="only 2D keypoints.*xekbc triangulate CAMDIR CAMDIR"):
        load_demo(sc.folders[0])


@settings(max_examples=25, deadline=None)
@given(
    points=st.lists(st.tuples(*[st.floats(-0.8, 0.8)] * 3), min_size=1, max_size=12),
    distortion=st.floats(-0.3, 0.3),
    cameras=st.integers(2, 5),
)
def test_exact_projections_are_triangulated_exactly(points, distortion: float, cameras: int) -> None:
    """Any point in front of any rig, projected through distortion and undistorted again, is found
    again to well under a millimetre, with every view used."""
    world = np.array(points) + np.array([0.0, 0.0, 1.0])
    cams = []
    for i in range(cameras):
        angle = np.radians(-70 + 140 * i / (cameras - 1))
        rot, t = look_at(np.array([3 * np.cos(angle), 3 * np.sin(angle), 1.4]), np.array([0.0, 0.0, 1.0]))
        dist = np.array([distortion, distortion / 4, 0.0, 0.0, 0.0])
        cams.append(Camera(f"c{i}", np.array([[900.0, 0, 640], [0, 900.0, 360], [0, 0, 1]]), dist, rot, t))
    uv = np.stack([undistort(c, project(c, world)) for c in cams], axis=1)
    result = triangulate(cams, uv, np.ones((len(world), cameras)))
    assert result.used.all()
    np.testing.assert_allclose(result.points, world, atol=1e-4)
    assert np.nanmax(result.error_px) < 0.05


def test_the_person_rules_and_a_given_track(scene) -> None:
    sc, calibration = scene
    base = TriangulationOptions(offsets=sc.offsets)
    by_centre = triangulate_views(
        sc.folders, calibration, TriangulationOptions(offsets=sc.offsets, person="centre")
    )
    assert "nearest the rig centre" in by_centre.report["person"]["why"]
    assert np.nanmedian(_errors(by_centre.sequence.keypoints, sc.truth)) < MEDIAN_ERROR_M
    tracks = triangulate_views(sc.folders, calibration, base).report["person"]
    assert tracks["possible_switches"] == []
    spectator = next(t["id"] for t in tracks["tracks"] if t["id"] != tracks["chosen"])
    given = triangulate_views(
        sc.folders, calibration, TriangulationOptions(offsets=sc.offsets, person=str(spectator))
    )
    assert given.report["person"]["chosen"] == spectator and "(given)" in given.report["person"]["why"]
    spectator_truth = sc.truth[::-1] + np.array([0.2, 1.7, 0.0])
    # seen by two cameras only: about 1.5 times the four-camera error
    assert np.nanmedian(_errors(given.sequence.keypoints, spectator_truth)) < 2 * MEDIAN_ERROR_M
    with pytest.raises(
        DemoFormatError, match=r"person '7': no such tracked person; the tracks are 0 \(48 frames"
    ):
        triangulate_views(sc.folders, calibration, TriangulationOptions(offsets=sc.offsets, person="7"))


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        ("{", r"cam01_000000000003_keypoints\.json: not a readable OpenPose JSON file"),
        ('{"version": 1.3}', r"field 'people' \(a list\) is missing"),
        (
            '{"people": [{"pose_keypoints_2d": "12"}]}',
            r"people\[0\]\.pose_keypoints_2d must be a flat list of numbers",
        ),
        ('{"people": [{"pose_keypoints_2d": [1, 2, 3, 4]}]}', r"has 4 numbers, not a multiple of 3"),
        ('{"people": [{"pose_keypoints_2d": [1, 2, 3]}]}', r"has 1 keypoints; supported are 25"),
        (
            '{"people": [{"pose_keypoints_2d": [' + "1, 2, 0.5, " * 17 + "1, 2, 0.5]}]}",
            r"changes between files",
        ),
        ('{"people": [{"pose_keypoints_2d": [1, 2, -1' + ", 0" * 72 + "]}]}", r"keypoint 0 .*negative score"),
    ],
)
def test_malformed_camera_files_are_refused_naming_the_file(
    scene, tmp_path: Path, content: str, pattern: str
) -> None:
    sc, calibration = scene
    cams = [tmp_path / "cam01", tmp_path / "cam02"]
    for src, dst in zip(sc.folders[:2], cams, strict=True):
        dst.mkdir()
        for f in sorted(src.iterdir())[:6]:
            (dst / f.name).write_bytes(f.read_bytes())
    (cams[0] / "cam01_000000000003_keypoints.json").write_text(content)
    with pytest.raises(DemoFormatError, match=pattern) as info:
        triangulate_views(cams, calibration)
    assert "\n" not in str(info.value)


def test_file_names_without_a_frame_number_or_twice_the_same_are_refused(scene, tmp_path: Path) -> None:
    sc, calibration = scene
    cams = [tmp_path / "a" / "cam01", tmp_path / "a" / "cam02"]
    for src, dst in zip(sc.folders[:2], cams, strict=True):
        dst.mkdir(parents=True)
        for f in sorted(src.iterdir())[:4]:
            (dst / f.name).write_bytes(f.read_bytes())
    first = sorted(cams[1].iterdir())[0]
    (cams[1] / "cam02_take_000000000000_keypoints.json").write_bytes(first.read_bytes())
    with pytest.raises(
        DemoFormatError, match=r"cam02_000000000000_keypoints\.json and .* carry the same frame number 0"
    ):
        triangulate_views(cams, calibration)
    (cams[1] / "cam02_take_000000000000_keypoints.json").unlink()
    (cams[1] / "last_keypoints.json").write_bytes(first.read_bytes())
    with pytest.raises(DemoFormatError, match=r"last_keypoints\.json: the file name carries no frame number"):
        triangulate_views(cams, calibration)


def test_demo_info_on_the_camera_folders_agrees_with_demo_info_on_the_output(
    scene, tmp_path: Path, capsys
) -> None:
    sc, calibration = scene
    offsets = ",".join(map(str, sc.offsets))
    folders = [str(f) for f in sc.folders]
    out = tmp_path / "out"
    assert (
        main(
            [
                "triangulate",
                *folders,
                "--calibration",
                str(calibration),
                "--out",
                str(out),
                "--offsets",
                offsets,
                "--fps",
                "60",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["demo-info", str(out), "--json"]) == 0  # the frame rate comes from the report
    from_output = json.loads(capsys.readouterr().out)
    assert from_output["fps"] == 60
    assert any("from triangulation_report.json" in note for note in from_output["notes"])
    command = ["demo-info", *folders, "--calibration", str(calibration), "--offsets", offsets, "--fps", "60"]
    assert main([*command, "--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    for key in ("frames", "fps", "missing_keypoints", "upper_arm_m", "forearm_m", "scale_constant_m"):
        assert direct[key] == pytest.approx(from_output[key], abs=1e-5), key
    np.testing.assert_allclose(direct["elbow_flexion_deg"], from_output["elbow_flexion_deg"], atol=1e-3)
    for name, span in direct["joint_range_deg"].items():
        np.testing.assert_allclose(span, from_output["joint_range_deg"][name], atol=1e-3)
    assert direct["format"] == "openpose_multiview" and from_output["format"] == "openpose"
    assert main(["demo-info", *folders[:2]]) == 2
    assert "2 paths given; demo-info reads one demonstration" in capsys.readouterr().err


_JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=False)
    | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=8,
)


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_mutated_camera_files_are_read_or_refused_in_one_line(scene, tmp_path_factory, data) -> None:
    """A valid camera file with one JSON node replaced is read, or refused with a DemoFormatError."""
    from lerobot_xekbc.skeleton.openpose2d import read_camera_folder

    sc, _ = scene
    doc = json.loads(sorted(sc.folders[0].iterdir())[1].read_text())
    person = data.draw(st.integers(0, len(doc["people"]) - 1))
    field = data.draw(st.sampled_from(["pose_keypoints_2d", "hand_right_keypoints_2d", "person_id", None]))
    value = data.draw(_JSON_VALUES)
    if field is None:
        doc["people"][person] = value
    elif field == "pose_keypoints_2d" and data.draw(st.booleans()):
        points = doc["people"][person][field]
        points[data.draw(st.integers(0, len(points) - 1))] = value
    else:
        doc["people"][person][field] = value
    folder = tmp_path_factory.mktemp("fuzz") / "cam01"
    folder.mkdir()
    (folder / "cam01_000000000000_keypoints.json").write_text(json.dumps(doc))
    try:
        view = read_camera_folder(folder)
    except DemoFormatError as err:
        assert "\n" not in str(err) and str(folder) in str(err)
    else:
        assert np.isfinite(view.body).all() and (view.body[..., 2] >= 0).all()


def test_frames_before_and_after_the_demonstrator_are_left_out(tmp_path: Path) -> None:
    from rig_fixtures import detections

    truth = load_demo(Path(__file__).resolve().parents[1] / "lerobot_xekbc/skeleton/demos/circle").keypoints[
        :30, :, :3
    ]
    cams = make_rig(np.nanmean(truth.reshape(-1, 3), axis=0), 3)
    rng = np.random.default_rng(2)
    for cam in cams:
        body = detections(cam, truth, rng, drop=0.0)
        write_camera_folder(
            tmp_path / cam.name, [[{"body": body[t]}] if 5 <= t < 27 else [] for t in range(30)]
        )
    write_toml(tmp_path / "calibration.toml", cams)
    cap = triangulate_views([tmp_path / c.name for c in cams], tmp_path / "calibration.toml")
    assert cap.sequence.num_frames == 22 and cap.first_frame == 5
    assert cap.report["first_frame"] == 5
    assert cap.report["frames_dropped"]["trimmed_before_first_and_after_last_seen"] == [5, 3]
    assert cap.report["frames_dropped"]["demonstrator_lost"] == []
    assert np.nanmedian(_errors(cap.sequence.keypoints, truth[5:27])) < MEDIAN_ERROR_M


def test_retarget_reads_the_camera_folders_directly(scene, tmp_path: Path, capsys) -> None:
    sc, calibration = scene
    offsets = ",".join(map(str, sc.offsets))
    out = tmp_path / "retarget"
    args = [*map(str, sc.folders), "--calibration", str(calibration), "--offsets", offsets]
    assert main(["retarget", *args, "--robot", "nao", "--out", str(out), "--no-rrd"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert "nao" in json.dumps(metrics)
    capsys.readouterr()
    assert main(["retarget", *map(str, sc.folders[:2]), "--robot", "nao", "--out", str(tmp_path / "r2")]) == 2
    assert "2 paths given; retarget reads one demonstration" in capsys.readouterr().err


def test_the_recording_holds_cameras_detections_skeleton_and_errors(scene, tmp_path: Path, capsys) -> None:
    from rrd_tools import column_values, entity_frames

    sc, calibration = scene
    out, rrd = tmp_path / "out", tmp_path / "capture.rrd"
    offsets = ",".join(map(str, sc.offsets))
    args = ["triangulate", *map(str, sc.folders), "--calibration", str(calibration), "--out", str(out)]
    assert main([*args, "--offsets", offsets, "--rrd", str(rrd)]) == 0
    assert f"recording: {rrd}" in capsys.readouterr().out
    frames = entity_frames(rrd)
    t = sc.truth.shape[0]
    for c, cam in enumerate(sc.cams):
        entity = f"/world/cameras/{cam.name}"
        assert entity in frames and f"{entity}/image" in frames  # pose and pinhole (static)
        assert len(frames[f"{entity}/image/detections"]) == t
        errors = frames[
            f"/plots/reprojection_error/{cam.name}"
        ]  # frames where the camera saw the demonstrator
        expected = [f for f in range(t) if not (c == MISSED_CAMERA and f in MISSED_FRAMES)]
        np.testing.assert_array_equal(errors, expected)
        np.testing.assert_allclose(
            np.array(column_values(rrd, f"{entity}/image", "image_from_camera")[0]).reshape(3, 3).T,
            cam.K,
            rtol=1e-6,
        )
        centre = np.array(column_values(rrd, entity, "translation")[0]).ravel()
        np.testing.assert_allclose(centre, -cam.R.T @ cam.t, atol=1e-5)  # the world is Z-up already
    assert len(frames["/world/human/skeleton/keypoints"]) == t
    first = np.array(column_values(rrd, "/world/cameras/cam01/image/detections", "positions")[0])
    pixels = json.loads(sorted(sc.folders[0].iterdir())[0].read_text())["people"]
    truth_2d = [np.array(p["pose_keypoints_2d"]).reshape(-1, 3) for p in pixels]
    demonstrator = min(truth_2d, key=lambda b: np.abs(b[b[:, 2] > 0, :2][:3] - first[:3]).sum())
    np.testing.assert_allclose(first, demonstrator[demonstrator[:, 2] > 0, :2], atol=1e-3)
    main([*args, "--offsets", offsets, "--rrd", str(out / "inside.rrd")])
    assert (out / "inside.rrd").exists() and (out / "triangulation_report.json").exists()
    capsys.readouterr()


def test_gap_reads_the_camera_folders_directly(scene, tmp_path: Path) -> None:
    sc, calibration = scene
    offsets = ",".join(map(str, sc.offsets))
    out = tmp_path / "gap"
    args = [*map(str, sc.folders), "--calibration", str(calibration), "--offsets", offsets]
    small = ["--epochs", "2", "--hidden-dim", "16", "--layers", "1", "--no-rrd"]
    assert main(["gap", *args, "--robot", "nao", "--out", str(out), *small]) == 0
    report = json.loads((out / "report.json").read_text())
    assert set(report["embodiments"]) == {"human", "nao"} and len(report["demos"]) == 1


def test_the_largest_rule_takes_the_demonstrator_over_a_smaller_farther_spectator(tmp_path: Path) -> None:
    """A child-sized spectator behind the demonstrator is seen by every camera in every frame, the
    demonstrator by two of the four in a third of the frames: most-views follows the spectator,
    largest the demonstrator, who looks larger to every camera."""
    from rig_fixtures import detections, scene_points

    truth, _ = scene_points(30)
    centre = np.nanmean(truth.reshape(-1, 3), axis=0)
    cams = make_rig(centre, 4)
    spectator = (truth[::-1] - centre) * 0.6 + centre + np.array([-1.6, 0.9, -0.3])  # smaller, farther
    rng = np.random.default_rng(4)
    for c, cam in enumerate(cams):
        body, other = detections(cam, truth, rng), detections(cam, spectator, rng)
        people = []
        for t in range(30):
            here = [{"body": other[t]}]
            if not (c < 2 and t % 3 == 0):
                here.insert(t % 2, {"body": body[t]})
            people.append(here)
        write_camera_folder(tmp_path / cam.name, people)
    write_toml(tmp_path / "calibration.toml", cams)
    folders = [tmp_path / c.name for c in cams]
    by_views = triangulate_views(folders, tmp_path / "calibration.toml")
    assert np.nanmedian(_errors(by_views.sequence.keypoints, spectator)) < 2 * MEDIAN_ERROR_M
    largest = triangulate_views(
        folders, tmp_path / "calibration.toml", TriangulationOptions(person="largest")
    )
    person = largest.report["person"]
    assert person["why"].startswith("the person who looks largest to the cameras")
    assert np.nanmedian(_errors(largest.sequence.keypoints, truth)) < MEDIAN_ERROR_M
    chosen = next(t for t in person["tracks"] if t["id"] == person["chosen"])
    other = next(t for t in person["tracks"] if t["id"] != person["chosen"])
    assert chosen["median_apparent_size"] > 1.5 * other["median_apparent_size"]
    assert chosen["median_extent_m"] > other["median_extent_m"]  # smaller in 3D as well
    assert chosen["camera_detections"] < other["camera_detections"]  # which most-views goes by


def test_build_dataset_reads_the_camera_folders_directly(scene, tmp_path: Path, capsys) -> None:
    from lerobot_xekbc.cli.build_dataset_cmd import DATASET_SMOOTHING
    from lerobot_xekbc.datasets import read_frames, read_info
    from lerobot_xekbc.demonstration import DemonstrationOptions, prepare
    from lerobot_xekbc.retarget import retarget

    sc, calibration = scene
    offsets = ",".join(map(str, sc.offsets))
    out = tmp_path / "datasets"
    args = [*map(str, sc.folders), "--calibration", str(calibration), "--offsets", offsets]
    assert main(["build-dataset", *args, "--robot", "nao", "--out", str(out)]) == 0
    assert "nao: local/xekbc_nao" in capsys.readouterr().out
    capture = triangulate_views(sc.folders, calibration, TriangulationOptions(offsets=sc.offsets))
    demo = prepare(capture.sequence, DemonstrationOptions(smoothing_hz=DATASET_SMOOTHING), "rig")
    frames = read_frames(read_info(out / "local" / "xekbc_nao"), ["observation.state", "action"])
    q = retarget(demo, "nao").imk.q  # as retarget and gap read the same folders
    np.testing.assert_allclose(frames["observation.state"], q[:-1], atol=1e-6)
    np.testing.assert_allclose(frames["action"], q[1:], atol=1e-6)
    provenance = json.loads((out / "local" / "xekbc_nao" / "meta" / "xekbc.json").read_text())
    assert provenance["episodes"][0]["source"]["format"] == "openpose_multiview"
    assert main(["build-dataset", *args, "--robot", "nao", "--out", str(out), "--segment", "0:1"]) == 2
    assert "--segment is not taken with --calibration; triangulate first" in capsys.readouterr().err


def test_three_views_that_agree_within_the_limit_are_all_used_though_no_pair_admits_the_third() -> None:
    rig = make_rig(np.array([0.0, 0.0, 1.0]), count=3)
    cams = [Camera(c.name, c.K, np.zeros(5), c.R, c.t) for c in rig]
    point = np.array([0.05, 0.1, 1.2])
    offsets_px = np.array([[-20.9, -2.0], [-11.2, -6.6], [-4.9, -2.8]])  # detector noise, one view 21 px off
    uv = np.array(
        [
            [
                (c.R @ point + c.t)[:2] / (c.R @ point + c.t)[2] + o / c.focal
                for c, o in zip(cams, offsets_px, strict=True)
            ]
        ]
    )
    extr = np.stack([c.extrinsics for c in cams])
    focal = np.array([c.focal for c in cams])
    for pair in ((0, 1), (0, 2), (1, 2)):  # the premise: each pair's point leaves the third view beyond 15 px
        weights = np.zeros((1, 3))
        weights[0, list(pair)] = 1.0
        err, _ = reprojection_errors(extr, focal, uv, dlt(extr, uv, weights))
        assert err[0, 3 - sum(pair)] > 15.0
    solved = triangulate(cams, uv, np.ones((1, 3)), max_error_px=15.0)
    assert solved.used.all() and not solved.dropped.any()
    assert np.nanmax(solved.view_error_px) < 10.0
    assert (
        np.linalg.norm(solved.points[0] - point) < 0.1
    )  # the offsets lean one way: a biased, not a wrong, point


def test_where_two_views_see_a_keypoint_in_one_place_and_two_in_another_its_neighbours_in_time_decide() -> (
    None
):
    """Two views each (a left/right swap in two cameras): equal support, so without a prior the
    tighter pair wins; with the point's neighbours in time as prior, the pair that agrees with them."""
    rig = make_rig(np.array([0.0, 0.0, 1.0]), count=4)
    cams = [Camera(c.name, c.K, np.zeros(5), c.R, c.t) for c in rig]
    true_point, swapped = np.array([0.05, 0.1, 1.2]), np.array([0.05, 0.1, 0.95])  # a wrist and a hip
    noise_px = np.array([[3.0, -2.0], [-2.5, 2.0], [0.3, 0.2], [-0.2, 0.3]])  # the swapped pair agrees better

    def seen(cam: Camera, point: np.ndarray, offset: np.ndarray) -> np.ndarray:
        x = cam.R @ point + cam.t
        return x[:2] / x[2] + offset / cam.focal

    uv = np.array(
        [
            [
                seen(c, p, o)
                for c, p, o in zip(cams, [true_point, true_point, swapped, swapped], noise_px, strict=True)
            ]
        ]
    )
    plain = triangulate(cams, uv, np.ones((1, 4)))
    assert plain.used[0].tolist() == [False, False, True, True]  # the premise: the tighter, wrong pair
    guided = triangulate(cams, uv, np.ones((1, 4)), prior=(true_point + [0.01, 0.0, -0.01])[None])
    assert guided.used[0].tolist() == [True, True, False, False]
    assert (
        np.linalg.norm(guided.points[0] - true_point)
        < 0.05
        < 0.2
        < np.linalg.norm(plain.points[0] - true_point)
    )
    unknown = triangulate(cams, uv, np.ones((1, 4)), prior=np.full((1, 3), np.nan))  # no neighbours: no prior
    np.testing.assert_array_equal(unknown.used, plain.used)


def test_the_neighbour_median_leaves_the_frame_out_and_needs_two_neighbours() -> None:
    from lerobot_xekbc.skeleton.multiview import neighbour_median

    frames = np.array([0, 1, 2, 3, 4, 7])
    points = np.zeros((6, 1, 3))
    points[:, 0, 0] = [0.0, 1.0, 50.0, 3.0, 4.0, 7.0]  # frame 2 is an outlier
    median = neighbour_median(frames, points, window=2)[:, 0, 0]
    np.testing.assert_allclose(median[:5], [25.5, 3.0, 2.0, 4.0, 26.5])  # frame 2 is not its own neighbour
    assert np.isnan(median[5])  # frame 7: none of frames 5..9 around it solved
