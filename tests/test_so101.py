"""SO-101 datasets that LeRobot's own SO follower replays: names, order, units and the gripper.

The oracle is LeRobot's real ``SOFollower`` (lerobot/robots/so_follower), built from its config
without hardware; ``send_action`` runs unchanged over a motor bus whose transport (the packet
writes and reads below ``sync_write`` / ``sync_read``) is a recorder, so LeRobot's calibration and
normalisation turn the dataset's values into the raw goal positions the motors would receive.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.cards import load_card, read_card
from lerobot_xekbc.kinematics.hand_aperture import CLOSED_APERTURE, OPEN_APERTURE, gripper_opening
from lerobot_xekbc.kinematics.lerobot_units import arm_from_lerobot, arm_to_lerobot, lerobot_values
from lerobot_xekbc.resources import example_robot_data_dir
from lerobot_xekbc.skeleton.body25 import Body25Sequence, hand_index
from lerobot_xekbc.skeleton.openpose import write_openpose_folder

TICKS = 4096  # STS3215 resolution
HALF_RANGE = 1400  # calibrated range: middle 2048 +- 1400 ticks (+-123 degrees)


def lerobot_robot(robot_type: str, calibration_dir: Path, **config: object):  # noqa: ANN201
    """LeRobot's robot for a registered ``--robot.type``, built from its config, never connected."""
    from lerobot.robots import RobotConfig, so_follower  # noqa: F401  (registers the SO follower types)
    from lerobot.robots.utils import make_robot_from_config

    config_class = RobotConfig.get_choice_class(robot_type)
    return make_robot_from_config(
        config_class(port="/dev/null", id="test_arm", calibration_dir=calibration_dir, **config)
    )


def calibrate(robot) -> dict[str, tuple[int, int]]:  # noqa: ANN001
    """Give every motor a calibrated range around the middle tick, as LeRobot's calibration stores it."""
    from lerobot.motors import MotorCalibration

    ranges = {}
    for motor, m in robot.bus.motors.items():
        low, high = (0, TICKS - 1) if motor == "wrist_roll" else (2048 - HALF_RANGE, 2048 + HALF_RANGE)
        robot.calibration[motor] = MotorCalibration(
            id=m.id, drive_mode=0, homing_offset=0, range_min=low, range_max=high
        )
        ranges[motor] = (low, high)
    robot.bus.calibration = robot.calibration
    return ranges


class RecordingPort:
    """The bus's transport: goal positions written are recorded and read back as present positions."""

    def __init__(self, bus) -> None:  # noqa: ANN001
        self.bus = bus
        self.present = {m.id: 2048 for m in bus.motors.values()}
        self.goals: list[dict[str, int]] = []
        bus.port_handler.is_open = True  # the port reports open; nothing else of the bus changes
        bus._sync_write = self.sync_write
        bus._sync_read = self.sync_read

    def sync_write(self, addr: int, length: int, ids_values: dict[int, int], **_: object) -> int:
        goal_address = self.bus.model_ctrl_table["sts3215"]["Goal_Position"]
        assert (addr, length) == goal_address
        self.goals.append({self.bus._id_to_name(i): v for i, v in ids_values.items()})
        self.present.update(ids_values)
        return 0

    def sync_read(self, addr: int, length: int, motor_ids: list[int], **_: object) -> tuple[dict, int]:
        return {i: self.present[i] for i in motor_ids}, 0


# ----------------------------------------------------------------------------- cards
@pytest.mark.parametrize("name", ["so101", "so100", "ur5", "panda"])
def test_cards_load_from_example_robot_data(name: str) -> None:
    card = load_card(name)
    assert card.urdf.is_relative_to(example_robot_data_dir())
    assert card.floor == 0.0 and not card.model.limit_violations(card.home_q).any()
    assert card.K.K.shape[1] == 3 and card.model.dof in (5, 6, 7)
    if name.startswith("so10"):
        assert card.model.joint_names == (
            "shoulder_pan",
            "shoulder_lift",
            "elbow_flex",
            "wrist_flex",
            "wrist_roll",
        )


@pytest.mark.parametrize("name", ["so101", "so100"])
def test_card_names_what_lerobots_so_follower_expects(name: str, tmp_path: Path) -> None:
    card = load_card(name)
    robot = lerobot_robot(card.lerobot.robot_type, tmp_path)
    assert card.lerobot.feature_names == list(robot.action_features)
    assert card.lerobot.robot_name == robot.name
    assert list(robot.observation_features) == card.lerobot.feature_names
    assert card.lerobot.units == ("degrees" if robot.config.use_degrees else "range_m100_100")
    assert robot.bus.motors[card.lerobot.gripper].norm_mode.value == "range_0_100"


def _card_with(tmp_path: Path, table: str) -> Path:
    text = (Path(load_card("so101").card_path)).read_text()
    head = text.split("[lerobot]")[0]
    path = tmp_path / "arm.toml"
    path.write_text(head + "[lerobot]\n" + table)
    return path


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('robot_type = "so101_follower"\nmotor = ["a"]\n', "did you mean 'motors'"),
        ('motors = ["shoulder_pan"]\n', "lacks robot_type"),
        ('robot_type = "x"\nmotors = ["a", "a"]\n', "appear more than once"),
        ('robot_type = "x"\nmotors = ["a"]\nunits = "deg"\n', "must be one of degrees, radians"),
        ('robot_type = "x"\nmotors = ["a", "b"]\ngripper = "c"\n', "'c' is not one of the motors"),
        ('robot_type = "x"\nmotors = ["a", "g"]\ngripper = "g"\nzero = [0.0, 1.0]\n', "zero has 2 values"),
        (
            'robot_type = "x"\nmotors = ["a", "g"]\ngripper = "g"\ngripper_rest = 150\n',
            "outside the gripper's range",
        ),
        ('robot_type = "x"\nmotors = ["a"]\ngripper_open = nan\n', "finite number"),
    ],
)
def test_bad_lerobot_tables_are_refused_in_one_line(tmp_path: Path, table: str, message: str) -> None:
    with pytest.raises(RobotModelError, match=message) as caught:
        read_card(_card_with(tmp_path, table))
    assert "\n" not in str(caught.value) and "arm.toml" in str(caught.value)


def test_motors_must_drive_the_chain_joints(tmp_path: Path) -> None:
    table = (
        'robot_type = "so101_follower"\nmotors = ["shoulder_pan", "elbow", "gripper"]\ngripper = "gripper"\n'
    )
    with pytest.raises(RobotModelError, match="not in the chain"):
        load_card(_card_with(tmp_path, table))


def test_an_example_robot_data_path_outside_the_package_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "arm.toml"
    path.write_text('name = "arm"\nurdf = "example-robot-data:../x.urdf"\nbase_link = "a"\ntip_link = "b"\n')
    with pytest.raises(RobotModelError, match="no such file"):
        read_card(path)


# ----------------------------------------------------------------------------- units
angles = st.lists(st.floats(-1.6, 1.6), min_size=5, max_size=5)


@settings(max_examples=50, deadline=None)
@given(st.lists(angles, min_size=1, max_size=4), st.sampled_from(["so101", "so100"]))
def test_units_round_trip_and_degrees_are_the_urdf_angle_from_the_zero(q: list, name: str) -> None:
    card = load_card(name)
    spec, order, model = card.lerobot, card.lerobot_order, card.model
    q = np.array(q) + np.array(spec.zero or [0.0] * 5)
    values = arm_to_lerobot(q, spec, order, model.lower, model.upper)
    assert np.allclose(values, np.degrees(q - np.array(spec.zero or [0.0] * 5)))
    assert np.allclose(arm_from_lerobot(values, spec, order, model.lower, model.upper), q)
    for units in ("radians", "range_m100_100"):
        other = dataclasses.replace(spec, units=units)
        back = arm_from_lerobot(
            arm_to_lerobot(q, other, order, model.lower, model.upper), other, order, model.lower, model.upper
        )
        assert np.allclose(back, q)
    at_limits = arm_to_lerobot(
        np.array([model.lower, model.upper]),
        dataclasses.replace(spec, units="range_m100_100"),
        order,
        model.lower,
        model.upper,
    )
    assert np.allclose(at_limits, [[-100.0] * 5, [100.0] * 5])


def test_gripper_rests_without_a_hand_and_follows_an_opening() -> None:
    spec = load_card("so101").lerobot
    q = np.zeros((3, 5))
    order = list(range(5))
    still = lerobot_values(q, spec, order, -np.ones(5), np.ones(5))
    assert np.all(still[:, 5] == spec.gripper_rest)
    moving = lerobot_values(q, spec, order, -np.ones(5), np.ones(5), np.array([0.0, 0.5, 1.0]))
    assert np.allclose(moving[:, 5], [spec.gripper_closed, 50.0, spec.gripper_open])


# ----------------------------------------------------------------------------- the hand
def opening_hand(
    frames: int, fps: float, period_s: float = 2.0, seed: int = 0
) -> tuple[Body25Sequence, np.ndarray]:
    """A synthetic right-arm demo whose hand opens and closes: the thumb tip slides along its line to
    the index tip (aperture ratio 0.1 .. 1.07 of the palm), with the expected opening per frame."""
    demo = synthesize_demo(
        frames=frames, fps=fps, laps=1.0, jitter_m=0.0, dropped=0, with_hand=True, seed=seed
    )
    hand = demo.sequence.hand_right.copy()
    thumb, index, wrist, knuckle = (hand_index(n) for n in ("ThumbTip", "IndexTip", "Wrist", "MiddleMCP"))
    t = np.arange(frames) / fps
    share = 0.55 - 0.45 * np.cos(2 * np.pi * t / period_s)  # 0.1 (closed) .. 1.0 (as drawn)
    hand[:, thumb, :3] = hand[:, index, :3] + (hand[:, thumb, :3] - hand[:, index, :3]) * share[:, None]
    ratio = np.linalg.norm(hand[:, thumb, :3] - hand[:, index, :3], axis=1) / np.linalg.norm(
        hand[:, knuckle, :3] - hand[:, wrist, :3], axis=1
    )
    expected = np.clip((ratio - CLOSED_APERTURE) / (OPEN_APERTURE - CLOSED_APERTURE), 0.0, 1.0)
    return demo.sequence.with_keypoints(demo.sequence.keypoints, hand_right=hand), expected


def test_gripper_opening_is_the_thumb_index_aperture() -> None:
    sequence, expected = opening_hand(90, 30.0)
    assert np.allclose(gripper_opening(sequence), expected)
    assert expected.min() == 0.0 and expected.max() > 0.95
    without = sequence.with_keypoints(sequence.keypoints, hand_right=None)
    assert gripper_opening(without) is None
    hand = sequence.hand_right.copy()
    hand[10:20, hand_index("ThumbTip")] = [np.nan, np.nan, np.nan, 0.0]  # a gap is bridged
    opening = gripper_opening(sequence.with_keypoints(sequence.keypoints, hand_right=hand))
    assert np.all(np.isfinite(opening)) and np.allclose(opening[:10], expected[:10])
    assert np.all(
        (opening[10:20] >= min(expected[9], expected[20]) - 1e-9)
        & (opening[10:20] <= max(expected[9], expected[20]) + 1e-9)
    )


# ----------------------------------------------------------------------------- the dataset on the robot
@pytest.fixture(scope="module")
def so101_dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """``xekbc build-dataset DEMO --robot so101`` on a 2-second demo (15 fps) whose hand opens and
    closes; the collision checks on the SO-101's STL meshes take most of its time."""
    folder = tmp_path_factory.mktemp("so101")
    sequence, expected = opening_hand(30, 15.0)
    write_openpose_folder(sequence, folder / "demo")
    command = [sys.executable, "-m", "lerobot_xekbc.cli.main", "build-dataset", str(folder / "demo")]
    command += ["--robot", "so101", "--out", str(folder / "out"), "--smooth", "0"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return folder / "out" / "local" / "xekbc_so101", expected


def _frames(root: Path):  # noqa: ANN202
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/xekbc_so101", root=root, video_backend="pyav")


@pytest.mark.slow
def test_so101_dataset_has_lerobots_names_order_and_units(so101_dataset, tmp_path: Path) -> None:  # noqa: ANN001
    root, _ = so101_dataset
    dataset = _frames(root)
    robot = lerobot_robot("so101_follower", tmp_path)
    assert dataset.features["action"]["names"] == list(robot.action_features)
    assert dataset.features["observation.state"]["names"] == list(robot.observation_features)
    assert dataset.meta.robot_type == robot.name
    meta = json.loads((root / "meta" / "xekbc.json").read_text())
    assert meta["lerobot"]["units"] == "degrees" and meta["joint_names"][0] == "shoulder_pan"
    frame = dataset[5]
    arm = frame["observation.state"].numpy()[:5]
    assert np.allclose(arm, np.degrees(frame["xekbc.q_imk"].numpy()), atol=1e-3)


def test_the_policy_steps_within_the_so101_s_speed_limits_in_degrees(so101_dataset) -> None:  # noqa: ANN001
    """xekbc_ibc's statistics of the SO-101 dataset limit each motor's step to one frame of its
    joint's speed limit, in degrees; the gripper, whose speed the chain does not state, is unlimited."""
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.policy import fit_statistics

    root, _ = so101_dataset
    info = read_info(root)
    stats = json.loads((root / "meta" / "stats.json").read_text())
    names = [name.removesuffix(".pos") for name in info.features["observation.state"]["names"]]
    statistics = fit_statistics(stats, len(names), 0.01, 0.05, info)
    model = load_card("so101").model
    for name, limit in zip(names, statistics.step_limit.tolist(), strict=True):
        if name == "gripper":
            assert limit == float("inf")
        else:
            speed = model.velocity_limit[list(model.joint_names).index(name)]
            assert limit == pytest.approx(np.degrees(speed) / info.fps, rel=1e-6), name


@pytest.mark.slow
def test_lerobots_send_action_writes_the_retargeted_angles(so101_dataset, tmp_path: Path) -> None:  # noqa: ANN001
    root, expected = so101_dataset
    dataset = _frames(root)
    robot = lerobot_robot("so101_follower", tmp_path, max_relative_target=30.0)
    ranges = calibrate(robot)
    port = RecordingPort(robot.bus)
    names = dataset.features["action"]["names"]
    first = dict(zip(names, dataset[0]["observation.state"].numpy().tolist(), strict=True))
    ids = {robot.bus.motors[name.removesuffix(".pos")].id: value for name, value in first.items()}
    port.present.update(robot.bus._unnormalize(ids))  # the arm starts where the episode starts
    from lerobot.processor import make_default_robot_action_processor

    process = make_default_robot_action_processor()
    for index in range(dataset.num_frames):  # lerobot-replay's loop, as its replay() runs it
        action_array = dataset[index]["action"]
        action = {name: action_array[i] for i, name in enumerate(names)}
        robot.send_action(process((action, robot.get_observation())))
    assert len(port.goals) == dataset.num_frames
    q_next = np.array([dataset[i]["xekbc.q_imk"].numpy() for i in range(1, dataset.num_frames)])
    arm = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
    for step, goal in enumerate(port.goals[:-1]):
        for j, motor in enumerate(arm):
            low, high = ranges[motor]
            degrees = (goal[motor] - (low + high) / 2) * 360.0 / (TICKS - 1)
            assert abs(degrees - np.degrees(q_next[step, j])) <= 360.0 / (TICKS - 1) + 1e-6, (step, motor)
    # the gripper: 0..100 over its calibrated range, following the demonstrator's hand
    low, high = ranges["gripper"]
    gripper = np.array([(g["gripper"] - low) / (high - low) for g in port.goals])
    target = expected[1 : len(gripper) + 1]
    assert np.abs(gripper - target).max() < 0.02
    assert gripper.min() < 0.05 and gripper.max() > 0.9
