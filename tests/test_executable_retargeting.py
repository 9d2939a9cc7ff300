"""Retargeting a capture that looks real: every robot's IMK motion is one it can execute.

The capture is synthesised like a noisy, gappy 60 Hz mocap take of a person whose right arm hangs
below the shoulder, swings out to the side and up, reaches forward fast and comes back, while the
torso sways: 1 cm keypoint noise, runs of missing wrist and elbow keypoints up to 5 frames long (the gap filler's limit).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from skeleton_fixtures import (
    FOREARM,
    STANDING,
    UPPER_ARM,
    azure_document,
    bvh_motion,
    bvh_text,
    max_hierarchy,
)

from lerobot_xekbc.demonstration import DemonstrationOptions, load_demonstration, prepare
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.human_fit import unexplained_jumps
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.retarget.executability import infeasibilities
from lerobot_xekbc.skeleton import write_openpose_folder, write_trc
from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, Body25Sequence, Keypoint, Provenance

ROBOTS = ("nao", "amir", "mh5", "lbr")
FPS = 60.0


def capture_like(seconds: float = 8.0, seed: int = 3) -> Body25Sequence:
    """A right-arm take with the arm hanging, abducting, reaching fast; noise, gaps, torso sway."""
    rng = np.random.default_rng(seed)
    frames = int(seconds * FPS)
    t = np.arange(frames) / FPS
    # forward raise (0 = hanging), abduction to the side, elbow flexion: slow, then a fast reach
    raise_ = (
        0.15
        + 0.55 * (1 - np.cos(2 * np.pi * t / seconds))
        + 0.35 * np.exp(-(((t - 0.7 * seconds) / 0.25) ** 2))
    )
    abduct = 0.1 + 0.5 * np.sin(np.pi * t / seconds) ** 2
    flex = 0.3 + 0.7 * (1 - np.cos(2 * np.pi * t / (0.5 * seconds))) / 2
    upper = np.column_stack(
        (np.sin(raise_) * np.cos(abduct), -np.sin(abduct), -np.cos(raise_) * np.cos(abduct))
    )
    fore_angle = raise_ + flex
    fore = np.column_stack(
        (np.sin(fore_angle) * np.cos(abduct), -np.sin(abduct), -np.cos(fore_angle) * np.cos(abduct))
    )
    body = np.tile(np.array([STANDING[n] for n in BODY25_NAMES]), (frames, 1, 1))
    body[:, Keypoint.RElbow] = body[:, Keypoint.RShoulder] + UPPER_ARM * upper
    body[:, Keypoint.RWrist] = body[:, Keypoint.RElbow] + FOREARM * fore
    sway = Rotation.from_euler("z", 8.0 * np.sin(2 * np.pi * t / 5.0)[:, None], degrees=True).as_matrix()
    world = np.einsum("tij,tkj->tki", sway, body) + np.array([1.0, 0.3, 0.0])
    world += rng.normal(0.0, 0.01, world.shape)
    keypoints = np.concatenate((world, rng.uniform(0.4, 0.95, (frames, 25, 1))), axis=2)
    for name in ("RWrist", "RElbow", "RWrist", "LWrist", "RWrist"):
        start = int(rng.integers(10, frames - 20))
        keypoints[start : start + int(rng.integers(2, 6)), Keypoint[name]] = [np.nan, np.nan, np.nan, 0.0]
    return Body25Sequence(keypoints, FPS, None, Provenance("synthetic capture", (), {"seed": seed}, ()))


@pytest.fixture(scope="module")
def capture():  # noqa: ANN201
    return prepare(capture_like(), DemonstrationOptions())


@pytest.fixture(scope="module")
def results(capture):  # noqa: ANN001, ANN201
    return {robot: retarget(capture, load_card(robot)) for robot in ROBOTS}


def test_the_capture_is_as_hard_as_promised(capture) -> None:  # noqa: ANN001
    """The wrist hangs below the shoulder and the raw take has gaps on the right arm."""
    assert capture.motion.ee_position[:, 2].min() < -0.3  # torso frame: z up from the shoulder
    assert np.isnan(capture.raw.keypoints[:, Keypoint.RWrist, 0]).sum() >= 6


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_robot_can_execute_its_imk_motion(results, robot: str) -> None:  # noqa: ANN001
    result = results[robot]
    metrics = result.metrics()["imk"]
    assert infeasibilities(result, "imk") == [], robot
    assert metrics["limit_violations"] == 0 and metrics["unconverged_frames"] == 0
    assert metrics["peak_speed_over_limit"] <= 1.0 + 1e-6
    assert metrics["self_collision_frames"] == 0 and metrics.get("floor_frames", 0) == 0


@pytest.mark.parametrize("robot", ROBOTS)
def test_no_jump_the_wrist_does_not_explain(capture, results, robot: str) -> None:  # noqa: ANN001
    assert unexplained_jumps(capture.motion).size == 0
    assert unexplained_jumps(capture.motion, results[robot].q_target).size == 0


def test_ik_alone_would_put_the_floor_mounted_arms_into_the_floor(results) -> None:  # noqa: ANN001
    """The comparison that makes the checks matter: IK follows the hanging arm below the base."""
    for robot in ("amir", "mh5", "lbr"):
        assert results[robot].metrics()["ik"]["floor_frames"] > 0, robot
        assert any(problem.check == "floor" for problem in infeasibilities(results[robot], "ik"))


def ik_leaves_the_path_unreached(result) -> bool:  # noqa: ANN001
    """IK more than 1 cm from the target on at least 10 % of the frames."""
    return bool(np.mean(result.ik_error > 0.01) >= 0.10)


def test_imk_draws_the_path_ik_leaves_unreached_better_than_ik(results) -> None:  # noqa: ANN001
    """The paper's Fig. 12 claim on a capture: where IK misses the path by more than 1 cm on at least
    10 % of frames (the floor-mounted arms), IMK's similarity-invariant shape error is below IK's,
    by drawing the path smaller where the arm can draw it (the size is reported)."""
    assert all(ik_leaves_the_path_unreached(results[robot]) for robot in ("amir", "mh5", "lbr"))
    for robot in ROBOTS:
        metrics = results[robot].metrics()
        if ik_leaves_the_path_unreached(results[robot]):
            assert metrics["imk"]["similarity_shape_error"] < metrics["ik"]["similarity_shape_error"], robot
            assert 0.3 - 1e-9 <= metrics["imk"]["placement_scale"] <= 1.5, robot


def add_spectator(folder) -> None:  # noqa: ANN001
    """A second, smaller person 2.7 m away in every OpenPose frame, swaying slowly."""
    for k, path in enumerate(sorted(folder.glob("*_keypoints.json"))):
        document = json.loads(path.read_text())
        if not document["people"]:
            continue
        points = np.array(document["people"][0]["pose_keypoints_3d"], float).reshape(-1, 4)
        other = points.copy()
        other[:, :3] = 0.9 * other[:, :3] + np.array([2500.0, -1200.0, 0.0]) + 30.0 * np.sin(k / 20)
        other[points[:, 3] == 0] = 0.0
        document["people"].append({"person_id": [-1], "pose_keypoints_3d": other.ravel().tolist()})
        path.write_text(json.dumps(document))


@pytest.mark.parametrize("form", ["trc_mm", "openpose", "openpose_spectator"])
def test_the_capture_read_from_a_file_retargets_the_same_way(tmp_path, capture, form: str) -> None:  # noqa: ANN001
    """Written as a millimetre TRC (Y up) or an OpenPose 3D folder (mm, rounded to 0.1 mm, Y down) and
    read back with unstated units and axes (and with another person in view),
    the capture gives every robot an executable IMK motion, as the in-memory one does."""
    sequence = capture_like()
    if form == "trc_mm":
        path = write_trc(sequence, tmp_path / "take.trc", units="mm", up="y")
    else:
        write_openpose_folder(
            sequence, tmp_path / "take", up="-y", decimals=1
        )  # millimetres, camera-like Y down
        path = tmp_path / "take"
        if form == "openpose_spectator":
            add_spectator(path)
    options = DemonstrationOptions(
        reader_options={} if form == "trc_mm" else {"fps": FPS}
    )  # OpenPose files carry no rate
    demo = load_demonstration(path, options)
    assert demo.motion.fps == FPS
    assert np.median(np.abs(demo.motion.q - capture.motion.q)) < 0.01  # units and axes read right
    for robot in ROBOTS:
        result = retarget(demo, load_card(robot))
        assert infeasibilities(result, "imk") == [], (form, robot)
        assert result.metrics()["imk"]["unconverged_frames"] == 0


@pytest.mark.parametrize("form", ["bvh", "azure_kinect"])
def test_captures_of_the_other_formats_retarget_executably(tmp_path, form: str) -> None:  # noqa: ANN001
    """A mocap BVH whose body walks and turns while the right arm swings below the shoulder (its
    wrist path runs through the floor-mounted arms' bases), and an Azure Kinect body-tracking file
    with a second body in view: every robot's IMK motion stays inside its limits, out of itself and
    out of the floor."""
    if form == "bvh":
        path = tmp_path / "take.bvh"
        path.write_text(bvh_text(max_hierarchy(), bvh_motion(120)))
    else:
        path = tmp_path / "take.json"
        path.write_text(json.dumps(azure_document(120, extra_body_offset_m=2.0)))
    demo = load_demonstration(path)
    for robot in ROBOTS:
        result = retarget(demo, load_card(robot))
        metrics = result.metrics()["imk"]
        assert infeasibilities(result, "imk") == [], (form, robot)
        assert metrics["unconverged_frames"] == 0
        assert metrics["self_collision_frames"] == 0 and metrics["floor_frames"] == 0
        if ik_leaves_the_path_unreached(result):  # IMK keeps more of the shape IK cannot reach
            assert metrics["similarity_shape_error"] < result.metrics()["ik"]["similarity_shape_error"], robot
