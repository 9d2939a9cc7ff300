"""Camera calibrations: OpenPose's XML (written by OpenCV's own FileStorage), Pose2Sim TOML, plain JSON
and Qualisys .qca.txt read into one convention, give the same triangulation, and are refused with
one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig_fixtures import build_scene, write_json, write_openpose_xml, write_qualisys, write_toml

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.skeleton.calibration import (
    CalibrationError,
    Camera,
    Rig,
    match_cameras,
    read_calibration,
)
from lerobot_xekbc.skeleton.multiview import TriangulationOptions, triangulate_views
from lerobot_xekbc.skeleton.triangulation import project


@pytest.fixture(scope="module")
def rig_files(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("calib")
    scene = build_scene(root, frames=24, cameras=3)
    write_toml(root / "rig.toml", scene.cams)
    write_json(root / "rig.json", scene.cams)
    write_json(root / "rig_c2w_mm.json", scene.cams, convention="camera_to_world", units="mm")
    write_openpose_xml(root / "openpose", scene.cams)
    write_qualisys(root / "rig.qca.txt", scene.cams)
    return scene, root


def _relative(rig: Rig) -> list[np.ndarray]:
    """Each camera's pose relative to the first (independent of the world frame)."""
    c0 = rig.cameras[0]
    return [np.hstack([c.R @ c0.R.T, (c.t - c.R @ c0.R.T @ c0.t)[:, None]]) for c in rig.cameras]


def test_the_formats_read_to_the_same_cameras(rig_files) -> None:
    scene, root = rig_files
    toml = read_calibration(root / "rig.toml")
    for path in ("rig.json", "rig_c2w_mm.json", "openpose", "rig.qca.txt"):
        other = read_calibration(root / path)
        assert other.names == toml.names == [c.name for c in scene.cams]
        for a, b in zip(toml.cameras, other.cameras, strict=True):
            np.testing.assert_allclose(a.K, b.K)
            np.testing.assert_allclose(a.dist[:4], b.dist[:4])
        for a, b in zip(_relative(toml), _relative(other), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
    for a, cam in zip(toml.cameras, scene.cams, strict=True):
        np.testing.assert_allclose(a.R, cam.R, atol=1e-12)
        np.testing.assert_allclose(a.t, cam.t, atol=1e-12)
    xml = read_calibration(root / "openpose")
    np.testing.assert_allclose(xml.cameras[0].R, np.eye(3), atol=1e-12)  # the first camera is the world
    assert "translations in mm (OpenPose's default" in xml.notes[0]
    assert toml.cameras[0].size == (1920, 1080) and xml.cameras[0].size is None


def test_the_formats_give_the_same_triangulation(rig_files) -> None:
    scene, root = rig_files
    options = TriangulationOptions(offsets=scene.offsets)
    results = {
        p: triangulate_views(scene.folders, root / p, options) for p in ("rig.toml", "rig.json", "openpose")
    }
    results["c2w"] = triangulate_views(scene.folders, root / "rig_c2w_mm.json", options)
    results["qualisys"] = triangulate_views(scene.folders, root / "rig.qca.txt", options)
    base = results["rig.toml"]
    err = np.linalg.norm(base.sequence.keypoints[..., :3] - scene.truth, axis=-1)
    assert np.nanmedian(err) < 0.006
    for name, cap in results.items():
        np.testing.assert_array_equal(cap.used, base.used, err_msg=name)
        np.testing.assert_allclose(cap.error_px, base.error_px, atol=1e-6, err_msg=name)
        # the same skeleton up to the world frame (OpenPose's is the first camera's): same distances
        a, b = cap.sequence.keypoints[..., :3], base.sequence.keypoints[..., :3]
        da = np.linalg.norm(a[:, :, None] - a[:, None], axis=-1)
        db = np.linalg.norm(b[:, :, None] - b[:, None], axis=-1)
        np.testing.assert_allclose(da, db, atol=1e-6, err_msg=name)
    assert any("up axis detected as -y" in n for n in results["openpose"].sequence.source.notes)


def test_qualisys_reads_in_the_capture_volume_frame_without_marker_cameras(rig_files, tmp_path: Path) -> None:
    scene, root = rig_files
    rig = read_calibration(root / "rig.qca.txt")
    assert rig.names == [c.name for c in scene.cams]  # the marker-only camera is left out
    assert any("1 inactive or marker-only camera(s) left out" in n for n in rig.notes)
    assert "positions in mm (Qualisys writes millimetres)" in rig.notes[0]
    for cam, truth in zip(rig.cameras, scene.cams, strict=True):
        np.testing.assert_allclose(cam.R, truth.R, atol=1e-12)  # the same world as the TOML, not a camera's
        np.testing.assert_allclose(cam.t, truth.t, atol=1e-9)
        np.testing.assert_allclose(cam.K, truth.K, atol=1e-12)
        assert cam.size == (1920, 1080)
    text = (root / "rig.qca.txt").read_text()
    head, tail = text.split('serial="cam01"')
    head += 'serial="cam01"'
    cases = {
        "no_focal.qca.txt": (
            head + tail.replace("focalLengthU=", "focalLength=", 1),
            r"attribute 'focalLengthU' is None",
        ),
        "skewed.qca.txt": (
            head + tail.replace('r11="', 'r11="2', 1),
            r"skewed\.qca\.txt camera 'cam01': <transform> rotation is not a rotation matrix",
        ),
        "cut.qca.txt": (
            text[: len(text) // 2],
            r"cut\.qca\.txt: not a readable Qualisys \.qca\.txt XML file",
        ),
        "other.qca.txt": ("<opencv_storage/>", r"not a Qualisys calibration \(no <calibration><cameras>\)"),
    }
    for name, (body, pattern) in cases.items():
        (tmp_path / name).write_text(body)
        with pytest.raises(CalibrationError, match=pattern) as info:
            read_calibration(tmp_path / name)
        assert "\n" not in str(info.value)


def test_xml_read_in_the_wrong_units_is_refused_saying_which_fit(rig_files) -> None:
    scene, root = rig_files
    with pytest.raises(
        XekbcError,
        match=r"people measure 1\.\d+e\+03 m across .* in m .*in mm they would .*--calibration-units mm",
    ):
        triangulate_views(
            scene.folders,
            root / "openpose",
            TriangulationOptions(offsets=scene.offsets, calibration_units="m"),
        )


def test_cameras_are_matched_by_name_or_in_order(rig_files) -> None:
    _, root = rig_files
    rig = read_calibration(root / "rig.toml")
    cams, note = match_cameras(rig, ["CAM-03", "cam01"])
    assert [c.name for c in cams] == ["cam03", "cam01"] and "by name" in note and "CAM-03 -> cam03" in note
    cams, note = match_cameras(rig, ["cam3_json", "cam_1_json"])  # leading zeros and suffixes ignored
    assert [c.name for c in cams] == ["cam03", "cam01"] and "by name" in note
    cams, note = match_cameras(rig, ["left", "right"])
    assert [c.name for c in cams] == ["cam01", "cam02"] and "in the order given" in note
    with pytest.raises(
        CalibrationError, match=r"rig\.toml: 4 camera folders but the calibration has 3 cameras"
    ):
        match_cameras(rig, ["a", "b", "c", "d"])


def _edit_toml(root: Path, path: Path, old: str, new: str) -> Path:
    """A copy of root/rig.toml at ``path`` with one edit."""
    text = (root / "rig.toml").read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


def test_refusals_name_the_file_and_field(rig_files, tmp_path: Path) -> None:
    scene, root = rig_files
    doc = json.loads((root / "rig.json").read_text())
    bad = json.loads(json.dumps(doc))
    bad["cameras"][1]["R"] = (2 * np.eye(3)).tolist()
    (tmp_path / "scaled.json").write_text(json.dumps(bad))
    bad["cameras"][1]["R"] = np.diag([1.0, 1.0, -1.0]).tolist()
    (tmp_path / "mirror.json").write_text(json.dumps(bad))
    bad = json.loads(json.dumps(doc))
    del bad["cameras"][2]["t"]
    (tmp_path / "no_t.json").write_text(json.dumps(bad))
    bad = json.loads(json.dumps(doc))
    bad["cameras"][0]["dist"] = [0.1, 0.2, 0.3]
    (tmp_path / "dist.json").write_text(json.dumps(bad))
    cases = {
        tmp_path
        / "scaled.json": r"scaled\.json cameras\[1\]: camera 'cam02' rotation is not a rotation matrix",
        tmp_path
        / "mirror.json": r"cameras\[1\]: camera 'cam02' rotation is not a rotation matrix \(a reflection",
        tmp_path / "no_t.json": r"no_t\.json cameras\[2\]: lacks field\(s\) t",
        tmp_path / "dist.json": r"camera 'cam01' distortion has 3 coefficients",
        _edit_toml(
            root, tmp_path / "k.toml", "matrix = [ [ 1100.0", "matrix = [ [ -1100.0"
        ): r"k\.toml \[cam01\]: camera "
        r"'cam01' intrinsics must be",
        tmp_path / "rig.yaml": r"rig\.yaml: no such calibration file",
    }
    storage = cv2.FileStorage(str(tmp_path / "no_extrinsics.xml"), cv2.FILE_STORAGE_WRITE)
    storage.write("Intrinsics", np.eye(3))
    storage.release()
    cases[tmp_path / "no_extrinsics.xml"] = r"no_extrinsics\.xml: field CameraMatrix is missing"
    (tmp_path / "broken.xml").write_text("<opencv_storage><Intrinsics>1</Intr")
    cases[tmp_path / "broken.xml"] = r"broken\.xml: OpenCV cannot parse it as FileStorage XML"
    (tmp_path / "notes.txt").write_text("x")
    cases[tmp_path / "notes.txt"] = r"notes\.txt: unknown calibration extension '\.txt'"
    for path, pattern in cases.items():
        with pytest.raises(CalibrationError, match=pattern) as info:
            read_calibration(path)
        assert "\n" not in str(info.value)


def test_keypoints_beyond_the_calibrated_image_size_are_refused(rig_files, tmp_path: Path) -> None:
    scene, root = rig_files
    _edit_toml(root, tmp_path / "small.toml", "size = [ 1920.0, 1080.0,]", "size = [ 960.0, 540.0,]")
    with pytest.raises(
        CalibrationError,
        match=r"cam01.*outside the calibrated image size 960x540 \(field size\) of camera 'cam01'",
    ):
        triangulate_views(scene.folders, tmp_path / "small.toml", TriangulationOptions(offsets=scene.offsets))


def test_a_missing_camera_is_refused(rig_files, tmp_path: Path) -> None:
    scene, root = rig_files
    doc = json.loads((root / "rig.json").read_text())
    doc["cameras"] = doc["cameras"][:2]
    (tmp_path / "two.json").write_text(json.dumps(doc))
    with pytest.raises(
        CalibrationError, match=r"3 camera folders but the calibration has 2 cameras \(cam01, cam02\)"
    ):
        triangulate_views(scene.folders, tmp_path / "two.json", TriangulationOptions(offsets=scene.offsets))


@settings(max_examples=40, deadline=None)
@given(rvec=st.tuples(*[st.floats(-3.0, 3.0)] * 3), t=st.tuples(*[st.floats(-5.0, 5.0)] * 3))
def test_rodrigues_and_matrix_rotations_read_alike(tmp_path_factory, rvec, t) -> None:
    """A TOML Rodrigues vector and the JSON matrix of the same rotation give one camera, which
    projects like OpenCV's own projectPoints."""
    root = tmp_path_factory.mktemp("rot")
    rot = cv2.Rodrigues(np.array(rvec))[0]
    k = [[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]]
    toml = (
        f'[a]\nname = "a"\nmatrix = {k}\ndistortions = [0.1, -0.02, 0.001, 0.0]\nrotation = {list(rvec)}\n'
        f"translation = {list(t)}\nfisheye = false\n"
    )
    (root / "c.toml").write_text(toml)
    doc = {
        "cameras": [{"name": "a", "K": k, "dist": [0.1, -0.02, 0.001, 0.0], "R": rot.tolist(), "t": list(t)}]
    }
    (root / "c.json").write_text(json.dumps(doc))
    a, b = read_calibration(root / "c.toml").cameras[0], read_calibration(root / "c.json").cameras[0]
    np.testing.assert_allclose(a.R, b.R, atol=1e-9)
    np.testing.assert_allclose(a.t, b.t)
    point = -a.R.T @ a.t + a.R.T @ np.array([0.1, -0.05, 2.0])  # 2 m in front of the camera
    expected = cv2.projectPoints(point[None], np.array(rvec), np.array(t), np.array(k), a.dist)[0].ravel()
    np.testing.assert_allclose(project(b, point[None])[0], expected, atol=1e-6)
    assert isinstance(a, Camera)


_JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3),
    max_leaves=10,
)


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_mutated_calibrations_are_read_or_refused_in_one_line(rig_files, tmp_path_factory, data) -> None:
    """A valid JSON or TOML calibration with one field replaced is read into finite cameras with
    rotations, or refused with a XekbcError naming the file."""
    _, root = rig_files
    doc = json.loads((root / "rig.json").read_text())
    cam = data.draw(st.integers(0, len(doc["cameras"]) - 1))
    field = data.draw(
        st.sampled_from(["K", "dist", "R", "t", "size", "fisheye", "name", "units", "convention"])
    )
    value = data.draw(_JSON_VALUES)
    if field in ("units", "convention"):
        doc[field] = value
    else:
        doc["cameras"][cam][field] = value
    path = tmp_path_factory.mktemp("fuzz") / "rig.json"
    path.write_text(json.dumps(doc))
    try:
        rig = read_calibration(path)
    except XekbcError as err:
        assert "\n" not in str(err) and str(path) in str(err)
    else:
        for c in rig.cameras:
            assert np.isfinite(c.K).all() and np.isfinite(c.t).all()
            np.testing.assert_allclose(c.R @ c.R.T, np.eye(3), atol=1e-9)
