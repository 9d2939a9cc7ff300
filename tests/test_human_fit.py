"""Human arm angles from keypoints: synthetic demo -> files -> reader -> fit recovers the truth."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_xekbc.demonstration import DemonstrationOptions, load_demonstration, prepare
from lerobot_xekbc.demonstration.synthetic import MOTIONS, synthesize_demo
from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.kinematics import HumanArmSpec, human_arm_model
from lerobot_xekbc.kinematics.human_fit import fit_human_arm
from lerobot_xekbc.skeleton import write_openpose_folder, write_trc

EXACT = DemonstrationOptions(smoothing_hz=None, dof=None)
# Stated tolerance with the default jitter (6 mm per keypoint) and the default 4 Hz smoothing.
JITTER_RMS_DEG = 3.0
JITTER_MAX_DEG = 8.0


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("with_hand", [False, True])
def test_noise_free_demo_through_openpose_files_recovers_the_angles_exactly(
    tmp_path, motion, with_hand
) -> None:  # noqa: ANN001
    truth = synthesize_demo(motion, frames=90, jitter_m=0.0, dropped=0, with_hand=with_hand, seed=3)
    write_openpose_folder(truth.sequence, tmp_path / "demo", units="mm", up="y")
    demo = load_demonstration(tmp_path / "demo", EXACT)
    assert demo.motion.spec.dof == (7 if with_hand else 5)
    np.testing.assert_allclose(demo.motion.q, truth.q, atol=1e-6)
    assert demo.motion.spec.upper_arm == pytest.approx(truth.spec.upper_arm, abs=1e-6)
    assert demo.motion.spec.forearm == pytest.approx(truth.spec.forearm, abs=1e-6)
    np.testing.assert_allclose(demo.motion.ee_position, truth.hand_path, atol=1e-6)


def test_noise_free_demo_through_a_trc_file_recovers_the_angles_exactly(tmp_path) -> None:  # noqa: ANN001
    truth = synthesize_demo("figure8", frames=60, jitter_m=0.0, dropped=0, seed=5)
    write_trc(truth.sequence, tmp_path / "demo.trc", units="mm", up="y")
    demo = load_demonstration(tmp_path / "demo.trc", EXACT)
    np.testing.assert_allclose(demo.motion.q, truth.q, atol=1e-6)


def test_jittered_demo_with_dropped_keypoints_stays_within_the_stated_tolerance(tmp_path) -> None:  # noqa: ANN001
    truth = synthesize_demo("circle")
    assert truth.sequence.missing_mask().any()
    write_openpose_folder(truth.sequence, tmp_path / "demo")
    demo = load_demonstration(tmp_path / "demo")
    error = np.degrees(demo.motion.q - truth.q)[:, 1:]  # shoulder roll is 0 in both
    assert np.sqrt((error**2).mean()) < JITTER_RMS_DEG
    assert np.abs(error).max() < JITTER_MAX_DEG
    unsmoothed = load_demonstration(tmp_path / "demo", DemonstrationOptions(smoothing_hz=None))
    raw_error = np.degrees(unsmoothed.motion.q - truth.q)[:, 1:]
    assert np.sqrt((raw_error**2).mean()) > np.sqrt((error**2).mean())  # smoothing helps


def test_the_fitted_arm_reproduces_the_keypoint_directions() -> None:
    truth = synthesize_demo("line", frames=50, jitter_m=0.01, dropped=0, seed=2)
    motion = fit_human_arm(truth.sequence, dof=5)
    model = human_arm_model(motion.spec)
    for t in range(0, 50, 7):
        origins = model.joint_origins(motion.q[t])
        upper = origins[3] / np.linalg.norm(origins[3])
        observed = motion.elbow[t] / np.linalg.norm(motion.elbow[t])
        np.testing.assert_allclose(upper, observed, atol=1e-9)
        fore = (origins[-1] - origins[3]) / motion.spec.forearm
        observed = (motion.wrist[t] - motion.elbow[t]) / np.linalg.norm(motion.wrist[t] - motion.elbow[t])
        np.testing.assert_allclose(fore, observed, atol=1e-9)


def test_straight_elbow_interpolates_the_humeral_rotation_from_its_neighbours() -> None:
    truth = synthesize_demo("circle", frames=40, jitter_m=0.0, dropped=0)
    kp = np.array(truth.sequence.keypoints)
    # Frame 20: move the wrist onto the shoulder-elbow line (straight arm).
    shoulder, elbow = kp[20, 2, :3], kp[20, 3, :3]
    kp[20, 4, :3] = elbow + (elbow - shoulder) * 0.8
    motion = fit_human_arm(truth.sequence.with_keypoints(kp), dof=5)
    assert motion.held_frames[20] and not motion.held_frames[19] and not motion.held_frames[21]
    others = np.arange(40) != 20
    np.testing.assert_allclose(motion.q[others], truth.q[others], atol=1e-6)  # the bent frames stay exact
    low, high = sorted((motion.q[19, 3], motion.q[21, 3]))
    assert low < motion.q[20, 3] < high  # humeral rotation: between its neighbours
    assert motion.q[20, 4] == pytest.approx(0.0, abs=1e-6)
    assert any("straight elbow" in note for note in motion.notes)


def test_a_frame_without_the_arm_is_named() -> None:
    truth = synthesize_demo("circle", frames=30, jitter_m=0.0, dropped=0)
    kp = np.array(truth.sequence.keypoints)
    kp[12, 3] = [np.nan, np.nan, np.nan, 0.0]
    with pytest.raises(DemoFormatError, match="frames 12 lack a torso or right-arm keypoint"):
        fit_human_arm(truth.sequence.with_keypoints(kp))
    with pytest.raises(DemoFormatError, match="7-DoF arm needs right-hand keypoints"):
        fit_human_arm(truth.sequence, dof=7)


def test_synthetic_demos_are_deterministic_and_anthropometric() -> None:
    a, b = synthesize_demo(seed=7), synthesize_demo(seed=7)
    np.testing.assert_array_equal(a.sequence.keypoints, b.sequence.keypoints)
    assert not np.array_equal(
        a.sequence.keypoints, synthesize_demo(seed=8).sequence.keypoints, equal_nan=True
    )
    assert a.spec == HumanArmSpec(0.186 * 1.7, 0.146 * 1.7, 0.049 * 1.7)
    model = human_arm_model(a.spec)
    assert not model.limit_violations(a.q).any()
    flexion = np.degrees(a.q[:, 4])
    assert flexion.min() > 20 and flexion.max() < 100  # a bent, natural elbow
    demo = prepare(a.sequence)
    assert demo.motion.clamped_frames.sum() == 0
