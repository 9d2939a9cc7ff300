"""Azure Kinect body tracking JSON: mapping, camera-to-world conversion, bodies, rates, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import (
    BODY25_NAMES,
    Keypoint,
    azure_kinect_from_dict,
    hand_index,
    load_demo,
    read_azure_kinect,
)

MAPPED = [i for i, n in enumerate(BODY25_NAMES) if n not in ("LSmallToe", "LHeel", "RSmallToe", "RHeel")]
UNMAPPED = [Keypoint.LSmallToe, Keypoint.LHeel, Keypoint.RSmallToe, Keypoint.RHeel]


def _write(tmp_path, doc, name="body.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def test_positions_hand_slots_and_frame_rate(tmp_path):
    seq = read_azure_kinect(_write(tmp_path, fx.azure_document()))
    truth = fx.world_body()
    np.testing.assert_allclose(seq.keypoints[:, MAPPED, :3], truth[:, MAPPED], atol=1e-9)
    assert seq.missing_mask()[:, UNMAPPED].all() and not seq.missing_mask()[:, MAPPED].any()
    slots = [hand_index(n) for n in ("Wrist", "MiddleMCP", "MiddleTip", "ThumbTip")]
    np.testing.assert_allclose(seq.hand_right[:, slots, :3], fx.world_hand()[:, slots], atol=1e-9)
    others = [i for i in range(21) if i not in slots]
    assert (seq.hand_right[:, others, 3] == 0).all()
    assert seq.fps == 30.0 and seq.source.format == "azure_kinect"
    notes = " | ".join(seq.source.notes)
    assert "median timestamp interval (33333 us)" in notes and "small toes and heels missing" in notes


def test_camera_axes_convention():
    doc = fx.azure_document(2)
    seq = azure_kinect_from_dict(doc)
    cam = np.array(doc["frames"][0]["bodies"][0]["joint_positions"][12])  # SHOULDER_RIGHT, camera mm
    np.testing.assert_allclose(
        seq.positions("RShoulder")[0], [cam[2], -cam[0], -cam[1]] / np.float64(1000), atol=1e-12
    )


def test_confidence_levels(tmp_path):
    doc = fx.azure_document(3)
    levels = [2] * 32
    levels[13] = 0  # ELBOW_RIGHT: NONE -> missing
    levels[14] = 1  # WRIST_RIGHT: LOW
    doc["frames"][1]["bodies"][0]["confidence_level"] = levels
    seq = azure_kinect_from_dict(doc)
    assert seq.missing_mask()[1, Keypoint.RElbow] and not seq.missing_mask()[[0, 2], Keypoint.RElbow].any()
    assert seq.confidence("RWrist")[1] == 0.5 and seq.confidence("RShoulder")[1] == 1.0
    assert seq.hand_right[1, 0, 3] == 0.5
    doc["frames"][1]["bodies"][0]["confidence_level"] = [5] * 32
    with pytest.raises(
        DemoFormatError,
        match=r"frames\[1\] \(frame_id 1\), bodies\[0\]: confidence_level must be 32 integers 0..3",
    ):
        azure_kinect_from_dict(doc)


def test_body_selection(tmp_path):
    doc = fx.azure_document(4, extra_body_offset_m=1.5)  # body 7 comes first and is half the size
    truth = fx.world_body(4)
    first = azure_kinect_from_dict(doc)
    assert any("body_id 7 selected" in n for n in first.source.notes)
    assert not np.allclose(first.positions("Neck"), truth[:, Keypoint.Neck])
    for choice in ("largest", 1):
        seq = azure_kinect_from_dict(doc, body=choice)
        np.testing.assert_allclose(seq.keypoints[:, MAPPED, :3], truth[:, MAPPED], atol=1e-9)
    del doc["frames"][2]["bodies"][1]
    assert azure_kinect_from_dict(doc, body=1).missing_mask()[2].all()
    with pytest.raises(DemoFormatError, match=r"body_id 3 does not occur; body ids present: \[1, 7\]"):
        azure_kinect_from_dict(doc, body=3)


def test_dropped_frames_and_fps_option():
    doc = fx.azure_document(6, drop_frames=(3,))
    seq = azure_kinect_from_dict(doc)
    assert seq.num_frames == 6 and seq.missing_mask()[3].all()
    np.testing.assert_allclose(seq.positions("RWrist")[5], fx.world_body(6)[5, Keypoint.RWrist], atol=1e-9)
    assert any("1 dropped frames" in n for n in seq.source.notes)
    given = azure_kinect_from_dict(doc, fps=15)
    assert given.fps == 15.0 and given.num_frames == 5
    for frame in doc["frames"]:
        del frame["timestamp_usec"]
    assert any("fps 30 assumed" in n for n in azure_kinect_from_dict(doc).source.notes)


def test_nan_with_confidence_names_frame_body_and_joint():
    doc = fx.azure_document(3)
    doc["frames"][2]["bodies"][0]["joint_positions"][14][0] = float("nan")
    with pytest.raises(
        DemoFormatError, match=r"frames\[2\] \(frame_id 2\), body_id 1: keypoint WRIST_RIGHT has x, y, z"
    ):
        azure_kinect_from_dict(doc, source="rec.json")
    doc["frames"][2]["bodies"][0]["confidence_level"] = [2] * 14 + [0] + [2] * 17
    assert azure_kinect_from_dict(doc).missing_mask()[2, Keypoint.RWrist]


def test_structure_errors():
    doc = fx.azure_document(2)
    doc["frames"][1]["bodies"][0]["joint_positions"] = doc["frames"][1]["bodies"][0]["joint_positions"][:31]
    with pytest.raises(
        DemoFormatError, match=r"frames\[1\] \(frame_id 1\), bodies\[0\]: joint_positions has shape \(31, 3\)"
    ):
        azure_kinect_from_dict(doc)
    doc = fx.azure_document(2)
    doc["joint_names"] = [n for n in doc["joint_names"] if n != "ELBOW_RIGHT"] + ["ELBOW_R"]
    with pytest.raises(DemoFormatError, match="joint_names lacks ELBOW_RIGHT"):
        azure_kinect_from_dict(doc)
    doc = fx.azure_document(2)
    del doc["joint_names"]
    assert any("order assumed" in n for n in azure_kinect_from_dict(doc).source.notes)
    for frame in doc["frames"]:
        frame["bodies"] = []
    with pytest.raises(DemoFormatError, match="no body was tracked in any of the 2 frames"):
        azure_kinect_from_dict(doc)
    with pytest.raises(DemoFormatError, match="no 'frames' list"):
        azure_kinect_from_dict({"joint_names": []})


def test_load_demo_detects_azure_json(tmp_path):
    path = _write(tmp_path, fx.azure_document(3))
    seq = load_demo(path, body="largest")
    assert seq.source.format == "azure_kinect" and seq.source.files == (str(path),)
    np.testing.assert_allclose(seq.positions("RElbow"), fx.world_body(3)[:, Keypoint.RElbow], atol=1e-9)
