"""``--robot.type=xekbc_sim``: a robot card's arm in PyBullet as a LeRobot robot.

LeRobot's own ``lerobot-replay`` plays an SO-101 dataset built by the project on it, and
``lerobot-rollout`` records a trained ``xekbc_ibc`` policy driving it. The robot's JSON log holds
what it was sent and where PyBullet's joints ended; the gripper and the safety cap are checked on
PyBullet's joints and LeRobot's ``ensure_safe_goal_position``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_so101 import opening_hand

from dataset_builders.build import BuildOptions, build_datasets
from lerobot_xekbc.errors import ParameterError
from lerobot_xekbc.skeleton.openpose import write_openpose_folder

LEROBOT_BIN = Path(sys.executable).parent
ARM = ["shoulder_pan.pos", "shoulder_lift.pos", "elbow_flex.pos", "wrist_flex.pos", "wrist_roll.pos"]
NAMES = [*ARM, "gripper.pos"]


def _env(tmp: Path) -> dict[str, str]:
    return {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_LEROBOT_HOME": str(tmp / "hf_lerobot"),
        "HF_LEROBOT_CALIBRATION": str(tmp / "calibration"),
    }


def _run(command: list[str], tmp: Path) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, env=_env(tmp), cwd=tmp)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return result


@pytest.fixture(scope="module")
def so101_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The project's builder on a 2-second demo whose hand opens and closes (the gripper moves)."""
    folder = tmp_path_factory.mktemp("so101")
    sequence, _ = opening_hand(30, 15.0)
    write_openpose_folder(sequence, folder / "demo")
    report = build_datasets([folder / "demo"], ["so101"], folder / "out", BuildOptions(progress=False))
    return report.datasets["so101"]


def _dataset(repo_id: str, root: Path):  # noqa: ANN202
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def _robot(tmp_path: Path, **config: object):  # noqa: ANN202
    from lerobot.robots import RobotConfig
    from lerobot.robots.utils import make_robot_from_config

    import lerobot_robot_xekbc  # noqa: F401  (registers xekbc_sim)

    config_class = RobotConfig.get_choice_class("xekbc_sim")
    return make_robot_from_config(config_class(calibration_dir=tmp_path / "calibration", **config))


def _joint_angle(robot, name: str) -> float:  # noqa: ANN001
    """A joint's angle read from PyBullet itself, not through the robot."""
    import pybullet as p

    sim = robot.sim
    for index in range(p.getNumJoints(sim.body, physicsClientId=sim.client)):
        if p.getJointInfo(sim.body, index, physicsClientId=sim.client)[1].decode() == name:
            return p.getJointState(sim.body, index, physicsClientId=sim.client)[0]
    raise AssertionError(name)


# ----------------------------------------------------------------------------- LeRobot's commands
@pytest.mark.slow
def test_lerobot_replay_drives_the_simulated_arm_through_the_episode(
    so101_dataset: Path, tmp_path: Path
) -> None:
    log = tmp_path / "replay.json"
    _run(
        [
            str(LEROBOT_BIN / "lerobot-replay"),
            "--robot.type=xekbc_sim",
            "--robot.card=so101",
            f"--robot.log_path={log}",
            "--dataset.repo_id=local/xekbc_so101",
            f"--dataset.root={so101_dataset}",
            "--dataset.episode=0",
            "--play_sounds=false",
        ],
        tmp_path,
    )
    dataset = _dataset("local/xekbc_so101", so101_dataset)
    assert dataset.features["action"]["names"] == NAMES
    actions = np.array([dataset[i]["action"].numpy() for i in range(dataset.num_frames)])
    q_next = np.degrees(np.array([dataset[i]["xekbc.q_imk"].numpy() for i in range(1, dataset.num_frames)]))
    steps = json.loads(log.read_text())["steps"]
    assert len(steps) == dataset.num_frames
    sent = np.array([[s["sent"][n] for n in NAMES] for s in steps])
    reached = np.array([[s["reached"][n] for n in NAMES] for s in steps])
    assert np.allclose(sent, actions, atol=1e-4)  # no cap: every action went to the arm as recorded
    # The arm starts at the card's home pose and catches up with the episode at its speed limit
    # (10 rad/s): from then on every joint is within 1.5 units of each goal, and settles on the last.
    settled = int(np.argmax(np.abs(reached - sent).max(axis=1) < 1.5))
    assert settled <= 8
    assert np.abs(reached - sent)[settled:].max() < 1.5
    assert np.abs(reached[-1] - sent[-1]).max() < 0.5
    assert np.abs(reached[settled:-1, :5] - q_next[settled:]).max() < 1.5  # degrees of the IMK angles
    # The gripper joint opened and closed with the demonstrator's hand.
    assert reached[:, 5].max() > 95.0 and reached[settled:, 5].min() < 5.0


@pytest.mark.slow
def test_a_trained_policy_runs_on_the_simulated_arm_and_is_recorded(
    so101_dataset: Path, tmp_path: Path
) -> None:
    out = tmp_path / "train"
    _run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            "--policy.type=xekbc_ibc",
            "--dataset.repo_id=local/xekbc_so101",
            f"--dataset.root={so101_dataset}",
            "--steps=4",
            "--save_freq=4",
            "--batch_size=16",
            "--policy.hidden_dim=32",
            "--policy.num_layers=2",
            "--policy.num_negatives=16",
            "--policy.inference_samples=64",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            "--num_workers=0",
            f"--output_dir={out}",
        ],
        tmp_path,
    )
    log, root = tmp_path / "rollout.json", tmp_path / "rollout"
    _run(
        [
            str(LEROBOT_BIN / "lerobot-rollout"),
            "--robot.type=xekbc_sim",
            "--robot.card=so101",
            f"--robot.log_path={log}",
            "--strategy.type=episodic",
            f"--policy.path={out / 'checkpoints' / 'last' / 'pretrained_model'}",
            "--dataset.repo_id=local/rollout_xekbc_so101",
            f"--dataset.root={root}",
            "--dataset.num_episodes=1",
            "--dataset.episode_time_s=2",
            "--dataset.single_task=imitate the demonstrated right-arm motion",
            "--dataset.push_to_hub=false",
            "--dataset.video=false",
            "--play_sounds=false",
            "--return_to_initial_position=false",
        ],
        tmp_path,
    )
    recorded = _dataset("local/rollout_xekbc_so101", root)
    assert recorded.meta.robot_type == "xekbc_sim" and recorded.num_episodes == 1
    assert recorded.features["action"]["names"] == NAMES
    assert recorded.features["observation.state"]["names"] == NAMES
    assert 30 <= recorded.num_frames <= 61  # 2 s at 30 fps on a loaded machine
    run = json.loads(log.read_text())
    steps = run["steps"]
    assert len(steps) == recorded.num_frames
    for i in range(recorded.num_frames):
        frame = recorded[i]
        action, state = frame["action"].numpy(), frame["observation.state"].numpy()
        before = run["initial"] if i == 0 else steps[i - 1]["reached"]
        assert np.allclose(action, [steps[i]["requested"][n] for n in NAMES], atol=1e-3)
        assert np.allclose(state, [before[n] for n in NAMES], atol=1e-3)
    assert np.isfinite([s["reached"][n] for s in steps for n in NAMES]).all()


# ----------------------------------------------------------------------------- the robot itself
def test_max_relative_target_caps_a_far_goal(tmp_path: Path) -> None:
    robot = _robot(tmp_path, max_relative_target=5)  # an integer, as a command line may give it
    robot.connect()
    try:
        start = robot.get_observation()
        far = {name: start[name] + (60.0 if name != "gripper.pos" else 80.0) for name in NAMES}
        sent = robot.send_action(far)
        assert sent == pytest.approx({name: start[name] + 5.0 for name in NAMES})
        moved = robot.get_observation()
        for name in ARM:
            assert 0.5 < moved[name] - start[name] <= 5.0 + 0.05, name
        near = {name: moved[name] - 2.0 for name in ARM}  # a goal within the cap goes through unchanged
        assert robot.send_action(near) == pytest.approx(near)
    finally:
        robot.disconnect()


def test_a_cap_per_motor_caps_each_motor_and_must_name_every_motor_sent(tmp_path: Path) -> None:
    from lerobot_robot_xekbc.errors import SimRobotError

    caps = {"shoulder_pan": 1.0, "shoulder_lift": 2.0, "elbow_flex": 3.0, "wrist_flex": 4.0}
    robot = _robot(tmp_path, max_relative_target=caps)
    robot.connect()
    try:
        start = robot.get_observation()
        sent = robot.send_action({f"{m}.pos": start[f"{m}.pos"] - 50.0 for m in caps})
        assert sent == pytest.approx({f"{m}.pos": start[f"{m}.pos"] - cap for m, cap in caps.items()})
        with pytest.raises(SimRobotError, match=r"no cap for the motors \['wrist_roll'\]"):
            robot.send_action({"shoulder_pan.pos": 3.0, "wrist_roll.pos": 3.0})
    finally:
        robot.disconnect()


def test_the_arm_and_gripper_reach_goals_in_lerobots_units_and_are_logged(tmp_path: Path) -> None:
    robot = _robot(tmp_path, log_path=tmp_path / "log.json")
    robot.connect()
    assert robot.get_observation()["gripper.pos"] == pytest.approx(0.0, abs=1e-6)
    assert _joint_angle(robot, "gripper") == pytest.approx(-0.174533, abs=1e-4)  # closed: lower limit
    goal = dict(zip(ARM, [20.0, -10.0, 15.0, 10.0, 5.0], strict=True))
    for _ in range(10):
        robot.send_action({**goal, "gripper.pos": 100.0})
    for name, value in goal.items():
        assert math.degrees(_joint_angle(robot, name.removesuffix(".pos"))) == pytest.approx(value, abs=0.05)
    assert _joint_angle(robot, "gripper") == pytest.approx(1.74533, abs=0.01)  # open: upper limit
    for _ in range(10):
        robot.send_action({"gripper.pos": 50.0})  # the arm keeps its goal
    assert _joint_angle(robot, "gripper") == pytest.approx((1.74533 - 0.174533) / 2, abs=0.01)
    assert robot.get_observation() == pytest.approx({**goal, "gripper.pos": 50.0}, abs=0.5)
    robot.disconnect()
    log = json.loads((tmp_path / "log.json").read_text())
    assert log["card"] == "so101" and log["units"] == "degrees" and log["gripper_simulated"]
    assert len(log["steps"]) == 20 and log["steps"][0]["requested"] == {**goal, "gripper.pos": 100.0}
    assert log["initial"]["wrist_flex.pos"] == pytest.approx(math.degrees(0.5))  # the card's home pose


def test_a_gripper_motor_without_a_urdf_joint_keeps_its_commanded_value(tmp_path: Path) -> None:
    from lerobot_xekbc.kinematics.cards import load_card

    text = Path(load_card("so101").card_path).read_text().split("[lerobot]")[0]
    card = tmp_path / "arm.toml"
    motors = '["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "hand"]'
    card.write_text(text + f'[lerobot]\nrobot_type = "arm"\nmotors = {motors}\ngripper = "hand"\n')
    robot = _robot(tmp_path, card=str(card))
    robot.connect()
    try:
        assert robot.gripper is None and robot.get_observation()["hand.pos"] == 0.0
        robot.send_action({"hand.pos": 42.0})
        assert robot.get_observation()["hand.pos"] == 42.0
        assert _joint_angle(robot, "gripper") == pytest.approx(0.0, abs=1e-3)  # still held at 0
        robot.send_action({"hand.pos": 130.0})  # kept inside the closed..open range
        assert robot.get_observation()["hand.pos"] == 100.0
    finally:
        robot.disconnect()


def test_a_card_without_a_lerobot_table_takes_its_joints_in_radians(tmp_path: Path) -> None:
    from lerobot_xekbc.kinematics.cards import load_card

    card = load_card("ur5")
    assert card.lerobot is None
    robot = _robot(tmp_path, card="ur5")
    assert list(robot.action_features) == list(card.model.joint_names)
    robot.connect()
    try:
        goal = {name: value + 0.1 for name, value in robot.get_observation().items()}
        for _ in range(20):
            robot.send_action(goal)
        assert robot.get_observation() == pytest.approx(goal, abs=2e-3)
    finally:
        robot.disconnect()


def test_bad_actions_and_settings_are_refused_by_name(tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    import pybullet as p
    from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

    from lerobot_robot_xekbc import XekbcSimConfig
    from lerobot_robot_xekbc.errors import SimRobotError
    from lerobot_robot_xekbc.viewer import Viewer

    for field, value in [
        ("fps", 0),
        ("substeps", 0),
        ("max_relative_target", -1.0),
        ("collision_margin", -0.01),
        ("card", ""),
    ]:
        with pytest.raises(ParameterError, match=f"--robot.{field}=") as caught:
            XekbcSimConfig(**{field: value})
        assert caught.value.field == field
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(SimRobotError, match="needs a display and DISPLAY is not set"):
        _robot(tmp_path, gui=True).connect()
    robot = _robot(tmp_path)
    assert robot.is_calibrated and not robot.is_connected
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()
    robot.connect()
    try:
        with pytest.raises(DeviceAlreadyConnectedError):
            robot.connect()
        with pytest.raises(SimRobotError, match=r"names \['elbow.pos'\], which are not motors"):
            robot.send_action({"elbow.pos": 1.0})
        with pytest.raises(SimRobotError, match="action 'elbow_flex.pos' must be a finite number"):
            robot.send_action({"elbow_flex.pos": float("nan")})
        # the viewer's arm (here a second headless client) follows the simulation's joints
        viewer = Viewer(robot.sim, mode=p.DIRECT)
        for _ in range(3):
            robot.send_action({"elbow_flex.pos": 30.0, "gripper.pos": 70.0})
        viewer.show()
        states = p.getJointStates(robot.sim.body, viewer.indices, physicsClientId=robot.sim.client)
        assert viewer.joint_positions() == pytest.approx([s[0] for s in states])
        assert viewer.joint_positions() != pytest.approx([0.0] * len(states), abs=0.1)
        viewer.close()
    finally:
        robot.disconnect()
