"""Gap filling and smoothing."""

from __future__ import annotations

import numpy as np
import pytest
import skeleton_fixtures as fx

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton import (
    FILLED_CONFIDENCE,
    REQUIRED_KEYPOINTS,
    Body25Sequence,
    Keypoint,
    fill_gaps,
    smooth,
)
from lerobot_xekbc.skeleton.gaps import missing_runs


def _with_missing(
    frames: int, holes: dict[str, list[int]], seq: Body25Sequence | None = None
) -> Body25Sequence:
    seq = seq or fx.synthetic_sequence(frames)
    kp = np.array(seq.keypoints)
    for name, idx in holes.items():
        kp[idx, Keypoint[name]] = [np.nan, np.nan, np.nan, 0.0]
    return seq.with_keypoints(kp)


def test_required_set():
    assert REQUIRED_KEYPOINTS == ("RShoulder", "RElbow", "RWrist", "LShoulder", "Neck", "MidHip")
    assert missing_runs(np.array([1, 1, 0, 1, 0, 0, 1], bool)) == [(0, 2), (3, 4), (6, 7)]


def test_short_gaps_are_interpolated_linearly():
    seq = _with_missing(20, {"RWrist": [5, 6, 7], "Neck": [0, 1], "MidHip": [19], "LHeel": list(range(20))})
    out = fill_gaps(seq)
    truth = seq.keypoints
    wrist = out.positions("RWrist")
    for k, f in enumerate([5, 6, 7]):
        expected = truth[4, Keypoint.RWrist, :3] + (k + 1) / 4 * (
            truth[8, Keypoint.RWrist, :3] - truth[4, Keypoint.RWrist, :3]
        )
        np.testing.assert_allclose(wrist[f], expected, atol=1e-12)
    np.testing.assert_array_equal(out.confidence("RWrist")[[4, 5, 6, 7, 8]], [0.9, 0.5, 0.5, 0.5, 0.9])
    np.testing.assert_array_equal(out.positions("Neck")[[0, 1]], truth[[2, 2], Keypoint.Neck, :3])  # held
    np.testing.assert_array_equal(out.positions("MidHip")[19], truth[18, Keypoint.MidHip, :3])
    assert out.missing_mask()[:, Keypoint.LHeel].all()  # outside the required set
    assert FILLED_CONFIDENCE == 0.5
    note = out.source.notes[-1]
    assert (
        "RWrist frames 5-7" in note
        and "Neck frames 0-1 (at the start)" in note
        and "MidHip frame 19 (at the end)" in note
    )
    assert "confidence 0.5" in note


def test_no_gaps_returns_the_same_sequence():
    seq = fx.synthetic_sequence(5)
    assert fill_gaps(seq) is seq


def test_long_gaps_are_refused_with_their_frame_ranges():
    seq = _with_missing(30, {"RElbow": list(range(10, 18)), "Neck": list(range(0, 7)), "RWrist": [3]})
    with pytest.raises(
        DemoFormatError,
        match=r"gaps longer than 5 frames .*Neck: frames 0-6 \(7 frames, at the start\); RElbow: frames 10-17 \(8 frames\)",
    ) as info:
        fill_gaps(seq)
    assert "RWrist" not in str(info.value)
    out = fill_gaps(seq, max_gap_frames=8)
    assert not out.missing_mask()[:, [Keypoint[n] for n in REQUIRED_KEYPOINTS]].any()
    assert fill_gaps(seq, keypoints=["RWrist"]).missing_mask()[10, Keypoint.RElbow]
    never = _with_missing(6, {"LShoulder": list(range(6))})
    with pytest.raises(DemoFormatError, match="LShoulder: never observed"):
        fill_gaps(never, max_gap_frames=100)


def test_pchip_fills_a_smooth_path_closely():
    seq = _with_missing(24, {"RWrist": [10, 11, 12]})
    truth = fx.synthetic_sequence(24).positions("RWrist")
    out = fill_gaps(seq, method="pchip")
    assert np.abs(out.positions("RWrist")[10:13] - truth[10:13]).max() < 2e-3
    assert out.confidence("RWrist")[11] == FILLED_CONFIDENCE
    with pytest.raises(DemoFormatError, match="unknown gap filling method 'cubic'"):
        fill_gaps(seq, method="cubic")


def test_smooth_removes_noise_and_keeps_slow_motion():
    frames = 300
    t = np.arange(frames) / 100.0
    kp = fx.with_confidence(np.zeros((frames, 25, 3)) + [0.0, 0.0, 1.0])
    slow = 0.1 * np.sin(2 * np.pi * 1.0 * t)
    noise = 0.01 * np.sin(2 * np.pi * 40.0 * t)
    kp[:, Keypoint.RWrist, 0] = slow + noise
    kp[100:110, Keypoint.RWrist] = [np.nan, np.nan, np.nan, 0.0]
    seq = Body25Sequence(keypoints=kp, fps=100.0)
    out = smooth(seq, cutoff_hz=6.0)
    x = out.positions("RWrist")[:, 0]
    assert np.isnan(x[100:110]).all() and out.missing_mask()[100:110, Keypoint.RWrist].all()
    inner = np.r_[20:90, 130:280]
    assert np.abs(x[inner] - slow[inner]).max() < 2e-3  # 40 Hz ripple (1 cm) gone, 1 Hz motion kept
    assert np.abs(seq.positions("RWrist")[inner, 0] - slow[inner]).max() > 9e-3
    np.testing.assert_allclose(out.positions("Neck"), seq.positions("Neck"), atol=1e-12)
    assert "Butterworth order 4, cutoff 6 Hz, zero-phase" in out.source.notes[-1]
    assert smooth(seq, cutoff_hz=None) is seq and smooth(seq, cutoff_hz=0) is seq
    with pytest.raises(DemoFormatError, match="Nyquist frequency 50 Hz"):
        smooth(seq, cutoff_hz=60)


def test_smooth_handles_short_runs_and_hands():
    seq = fx.synthetic_sequence(8)
    kp = np.array(seq.keypoints)
    kp[1::2, Keypoint.LElbow] = [np.nan, np.nan, np.nan, 0.0]  # runs of one frame
    out = smooth(seq.with_keypoints(kp), cutoff_hz=5.0)
    np.testing.assert_array_equal(out.positions("LElbow")[::2], kp[::2, Keypoint.LElbow, :3])
    assert out.hand_right is not None and np.isfinite(out.hand_right[..., :3]).all()
