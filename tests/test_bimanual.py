"""Both arms: the left arm fitted as the right arm of the mirrored body, and datasets for a pair of arms.

The oracle for the pair is LeRobot's real ``BiSOFollower`` (lerobot/robots/bi_so_follower), built from
its registered config without hardware; ``send_action`` runs unchanged down to each arm's motor bus,
whose transport is the recorder of tests/test_so101.py, so LeRobot's own routing, calibration and
normalisation turn the dataset's values into the raw goal positions each arm's motors would receive.
The demo is the synthetic pair of mirrored circles (``synthesize_demo(both_arms=True)``), without
keypoint noise so that the two arms' angles must agree to the fit's own precision.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_so101 import TICKS, RecordingPort, calibrate

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.demonstration import DemonstrationOptions, prepare, prepare_arms
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import DemoFormatError, XekbcError
from lerobot_xekbc.kinematics.human_fit import fit_human_arm, mirror_body
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.skeleton.body25 import Keypoint
from lerobot_xekbc.skeleton.openpose import write_openpose_folder

ARM = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
# Largest difference (rad) between the left arm's angles and the right arm's for mirrored motions
# without keypoint noise. The plane of the mirror moves with the swaying torso and the keypoints are
# smoothed before mirroring, so the arms differ by up to 1.2e-4 rad (measured); a wrong mirror (no
# left/right swap, a flipped axis) differs by tenths of a radian.
MIRROR_TOLERANCE = 5e-4


def _mirrored_circles(frames: int = 30, fps: float = 15.0):  # noqa: ANN202
    return synthesize_demo(frames=frames, fps=fps, laps=1.0, jitter_m=0.0, dropped=0, both_arms=True)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lerobot_xekbc.cli.main", *args], capture_output=True, text=True
    )


# ----------------------------------------------------------------------------- the left arm's fit
def test_the_left_arm_is_fitted_as_the_right_arm_of_the_mirrored_body() -> None:
    demo = _mirrored_circles(90, 30.0)
    sequence = demo.sequence
    twice = mirror_body(mirror_body(sequence)).keypoints
    assert np.allclose(twice, sequence.keypoints, atol=1e-12, equal_nan=True)
    arms = prepare_arms(sequence, DemonstrationOptions(), ("left", "right"))
    left, right = arms["left"].motion, arms["right"].motion
    assert left.arm == "left" and right.arm == "right" and arms["left"].arm == "left"
    assert np.abs(left.q - right.q).max() < MIRROR_TOLERANCE
    assert np.abs(left.q - demo.q).max() < 2e-3  # the truth: the right arm's angles
    # the mirrored body's right arm stands where the real left shoulder is: its upper arm has the
    # real left upper arm's length, and the lateral axis is reversed
    assert np.allclose(left.upper_arm_lengths, right.upper_arm_lengths, atol=1e-4)
    assert np.allclose(left.ee_position, right.ee_position, atol=1e-3)
    # the same fit through fit_human_arm(arm="left") on the prepared keypoints
    direct = fit_human_arm(arms["right"].sequence, dof=5, arm="left")
    assert np.array_equal(direct.q, left.q)
    # the right arm of the pair is the right arm alone, bit for bit
    alone = prepare(sequence, DemonstrationOptions())
    assert np.array_equal(alone.motion.q, right.q)
    single = synthesize_demo(frames=90, fps=30.0, laps=1.0, jitter_m=0.0, dropped=0).sequence.keypoints
    unchanged = [k for k in range(25) if k not in (Keypoint.LElbow, Keypoint.LWrist)]
    assert np.array_equal(single[:, unchanged], sequence.keypoints[:, unchanged], equal_nan=True)


def test_a_capture_without_an_arm_is_refused_naming_the_arm_and_file(tmp_path: Path) -> None:
    keypoints = np.array(_mirrored_circles().sequence.keypoints)
    keypoints[:, [Keypoint.LElbow, Keypoint.LWrist]] = [np.nan, np.nan, np.nan, 0.0]
    sequence = _mirrored_circles().sequence.with_keypoints(keypoints)
    folder = write_openpose_folder(sequence, tmp_path / "one_arm")[0].parent
    for arms in (("left",), ("left", "right")):
        with pytest.raises(DemoFormatError, match="the left arm is missing from the capture") as caught:
            prepare_arms(sequence, DemonstrationOptions(), arms, str(folder))
        assert str(folder) in str(caught.value) and "LElbow, LWrist" in str(caught.value)
        assert "the right arm is there (--arm right)" in str(caught.value)
    assert prepare(sequence, DemonstrationOptions()).motion.num_frames == 30  # the right arm still works
    with pytest.raises(XekbcError, match="left arm is missing"):
        build_datasets([folder], ["nao"], tmp_path / "out", BuildOptions(progress=False, bimanual=True))
    result = _cli(
        "build-dataset", str(folder), "--robot", "nao", "--arm", "left", "--out", str(tmp_path / "o")
    )
    assert result.returncode == 2
    assert "the left arm is missing from the capture" in result.stderr and str(folder) in result.stderr
    assert not (tmp_path / "o" / "local").exists()


# ----------------------------------------------------------------------------- datasets for a pair of arms
@pytest.fixture(scope="module")
def pair_datasets(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``xekbc build-dataset DEMO --robot so101 --robot nao --arm both`` on the mirrored circles."""
    folder = tmp_path_factory.mktemp("pair")
    write_openpose_folder(_mirrored_circles().sequence, folder / "demo")
    result = _cli(
        "build-dataset", str(folder / "demo"), "--robot", "so101", "--robot", "nao", "--arm", "both",
        "--out", str(folder / "out"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "bi_so101: local/xekbc_bi_so101" in result.stdout and "bi_nao: local/xekbc_bi_nao" in result.stdout
    return folder / "out" / "local"


def _dataset(root: Path, name: str):  # noqa: ANN202
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(f"local/{name}", root=root / name, video_backend="pyav")


def _column(dataset, key: str) -> np.ndarray:  # noqa: ANN001
    return np.stack(dataset.hf_dataset.with_format("numpy")[key])


def bi_so_follower(calibration_dir: Path, **arm_config: object):  # noqa: ANN201
    """LeRobot's bimanual SO follower from its registered config, never connected."""
    from lerobot.robots import RobotConfig, bi_so_follower  # noqa: F401  (registers bi_so_follower)
    from lerobot.robots.so_follower import SOFollowerConfig
    from lerobot.robots.utils import make_robot_from_config

    config_class = RobotConfig.get_choice_class("bi_so_follower")
    return make_robot_from_config(
        config_class(
            id="test_pair",
            calibration_dir=calibration_dir,
            left_arm_config=SOFollowerConfig(port="/dev/null", **arm_config),
            right_arm_config=SOFollowerConfig(port="/dev/null", **arm_config),
        )
    )


def test_the_pair_dataset_has_bi_so_followers_names_order_and_units(
    pair_datasets: Path, tmp_path: Path
) -> None:
    dataset = _dataset(pair_datasets, "xekbc_bi_so101")
    robot = bi_so_follower(tmp_path)
    assert dataset.features["action"]["names"] == list(robot.action_features)
    assert dataset.features["observation.state"]["names"] == list(robot.observation_features)
    assert dataset.meta.robot_type == robot.name == "bi_so_follower"
    assert list(robot.action_features)[:2] == ["left_shoulder_pan.pos", "left_shoulder_lift.pos"]
    meta = json.loads((pair_datasets / "xekbc_bi_so101" / "meta" / "xekbc.json").read_text())
    assert meta["bimanual"]["arms"] == ["left", "right"] and meta["lerobot"]["units"] == "degrees"
    assert meta["demonstration_options"]["arm"] == "both" and set(meta["episodes"][0]["arms"]) == {
        "left",
        "right",
    }
    state = _column(dataset, "observation.state")
    for offset, arm in ((0, "left"), (6, "right")):  # arm motors in degrees, the gripper at rest (closed)
        q = _column(dataset, f"xekbc.{arm}_q_imk")
        assert np.allclose(state[:, offset : offset + 5], np.degrees(q), atol=1e-3)
        assert np.all(state[:, offset + 5] == 0.0)
    assert dataset[3]["task"] == "imitate the demonstrated two-arm motion"


def test_bi_so_followers_send_action_writes_each_arms_retargeted_angles(
    pair_datasets: Path, tmp_path: Path
) -> None:
    from lerobot.processor import make_default_robot_action_processor

    dataset = _dataset(pair_datasets, "xekbc_bi_so101")
    robot = bi_so_follower(tmp_path, max_relative_target=30.0)
    arms = {"left": robot.left_arm, "right": robot.right_arm}
    ranges = {arm: calibrate(follower) for arm, follower in arms.items()}
    ports = {arm: RecordingPort(follower.bus) for arm, follower in arms.items()}
    names = dataset.features["action"]["names"]
    first = dict(zip(names, dataset[0]["observation.state"].numpy().tolist(), strict=True))
    for arm, follower in arms.items():  # each arm starts where its episode starts
        ids = {
            follower.bus.motors[name.removeprefix(f"{arm}_").removesuffix(".pos")].id: value
            for name, value in first.items()
            if name.startswith(f"{arm}_")
        }
        ports[arm].present.update(follower.bus._unnormalize(ids))
    process = make_default_robot_action_processor()
    for index in range(dataset.num_frames):  # lerobot-replay's loop
        action_array = dataset[index]["action"]
        action = {name: action_array[i] for i, name in enumerate(names)}
        robot.send_action(process((action, robot.get_observation())))
    for arm, port in ports.items():
        assert len(port.goals) == dataset.num_frames
        q_next = _column(dataset, f"xekbc.{arm}_q_imk")[1:]
        for step, goal in enumerate(port.goals[:-1]):
            for j, motor in enumerate(ARM):
                low, high = ranges[arm][motor]
                degrees = (goal[motor] - (low + high) / 2) * 360.0 / (TICKS - 1)
                assert abs(degrees - np.degrees(q_next[step, j])) <= 360.0 / (TICKS - 1) + 1e-6, (
                    arm,
                    step,
                    motor,
                )
    left = np.array([[g[m] for m in ARM] for g in ports["left"].goals])
    right = np.array([[g[m] for m in ARM] for g in ports["right"].goals])
    assert np.abs(left - right).max() <= 2  # mirrored circles: the same goals to a tick or two
    assert np.ptp(right, axis=0).max() > 100  # and the arms do move


@pytest.mark.parametrize("name", ["xekbc_bi_so101", "xekbc_bi_nao"])
def test_the_left_arms_motion_mirrors_the_right_ones(pair_datasets: Path, name: str) -> None:
    dataset = _dataset(pair_datasets, name)
    for column in ("human_q", "q_target", "q_imk", "q_jam"):
        left, right = _column(dataset, f"xekbc.left_{column}"), _column(dataset, f"xekbc.right_{column}")
        assert np.abs(left - right).max() < MIRROR_TOLERANCE, column
    assert np.ptp(_column(dataset, "xekbc.right_q_imk"), axis=0).max() > 0.3


def test_nao_both_arms_names_each_arms_joints(pair_datasets: Path) -> None:
    from lerobot_xekbc.kinematics.cards import load_card

    dataset = _dataset(pair_datasets, "xekbc_bi_nao")
    joints = list(load_card("nao").model.joint_names)
    expected = [f"left_{j}" for j in joints] + [f"right_{j}" for j in joints]
    assert dataset.features["observation.state"]["names"] == expected
    assert dataset.features["action"]["names"] == expected and dataset.meta.robot_type == "bi_nao"
    state = _column(dataset, "observation.state")
    q = np.concatenate([_column(dataset, "xekbc.left_q_imk"), _column(dataset, "xekbc.right_q_imk")], axis=1)
    assert np.allclose(state, q, atol=1e-6)  # radians, as a one-arm NAO dataset holds them
    card = (pair_datasets / "xekbc_bi_nao" / "README.md").read_text()
    assert "Two-arm motion" in card and "`left_RShoulderPitch`" in card


def test_retarget_both_arms_writes_each_arms_results(tmp_path: Path) -> None:
    folder = write_openpose_folder(_mirrored_circles().sequence, tmp_path / "demo")[0].parent
    out = tmp_path / "out"
    result = _cli("retarget", str(folder), "--robot", "nao", "--arm", "both", "--no-rrd", "--out", str(out))
    assert result.returncode == 0, result.stderr
    left, right = (RetargetResult.load(out / arm / "nao.npz") for arm in ("left", "right"))
    assert np.abs(left.imk.q - right.imk.q).max() < MIRROR_TOLERANCE
    metrics = {arm: json.loads((out / arm / "metrics.json").read_text()) for arm in ("left", "right")}
    assert metrics["left"]["arm"] == "left" and metrics["right"]["arm"] == "right"
