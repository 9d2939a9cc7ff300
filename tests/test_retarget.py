"""Imitation kinematics and retargeting (paper §3.3, Algorithm 1) on the real Pinocchio models."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from rrd_tools import entity_frames

from lerobot_xekbc.demonstration import DemonstrationOptions, load_demonstration, prepare
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.kinematics import RobotCard, load_card
from lerobot_xekbc.kinematics.imk import IMKParams, IMKSolver
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import RetargetResult, retarget, shape_error
from lerobot_xekbc.retarget.retarget import RetargetParams
from lerobot_xekbc.retarget.targets import tool_axis

ROBOTS = ("nao", "amir", "mh5", "lbr")


@pytest.fixture(scope="module")
def short_demo():  # noqa: ANN201
    return prepare(synthesize_demo("circle", frames=60, laps=0.5, seed=1).sequence)


@pytest.fixture(scope="module")
def short_results(short_demo):  # noqa: ANN001, ANN201
    return {robot: retarget(short_demo, robot) for robot in ROBOTS}


def test_shape_error_ignores_translation_and_scale_only() -> None:
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    circle = np.column_stack((np.zeros_like(t), np.cos(t), np.sin(t)))
    assert shape_error(3.0 * circle + [1, 2, 3], circle) == pytest.approx(0.0, abs=1e-12)
    squashed = circle * [1, 1, 0.3]
    assert 0.3 < shape_error(squashed, circle) < 0.6
    assert shape_error(np.ones_like(circle), circle) == pytest.approx(1.0)


def test_a_robot_identical_to_the_human_reproduces_path_and_angles(short_demo) -> None:  # noqa: ANN001
    spec = short_demo.motion.spec
    twin = RobotCard(
        "human_twin", Path("human_arm_5dof.urdf"), "torso", "wrist", kind="human", human_spec=spec
    )
    result = retarget(short_demo, twin)
    assert result.scale == pytest.approx(1.0) and result.mask.all()
    np.testing.assert_allclose(result.target_positions, short_demo.motion.ee_position, atol=1e-12)
    np.testing.assert_allclose(result.jam.q, short_demo.motion.q, atol=1e-12)
    np.testing.assert_allclose(result.jam.positions, short_demo.motion.ee_position, atol=1e-9)
    np.testing.assert_allclose(result.ik.positions, short_demo.motion.ee_position, atol=1e-4)
    # The trajectory solver stops once no joint moves 1e-3 rad in an iteration: within a millimetre.
    np.testing.assert_allclose(result.imk.positions, short_demo.motion.ee_position, atol=1e-3)
    np.testing.assert_allclose(
        result.imk.q, short_demo.motion.q, atol=0.02
    )  # 1.1 deg: IK leaks along the two rolls
    for method in ("ik", "jam"):
        assert result.metrics()[method]["shape_error"] < 1e-3
    assert result.metrics()["imk"]["shape_error"] < 5e-3


@pytest.mark.parametrize("robot", ROBOTS)
def test_reachable_targets_are_met_to_a_tenth_of_a_millimetre(robot: str) -> None:
    card = load_card(robot)
    model = card.model
    solver = IMKSolver(model, IMKParams(), tool_axis(model))
    rng = np.random.default_rng(7)
    span = np.minimum(model.upper - model.lower, 2 * np.pi)
    centre = card.home_q
    q_prev = card.home_q
    for step in range(40):  # a smooth random joint path inside the limits
        phase = 2 * np.pi * step / 40
        q_true = model.clip(centre + 0.25 * span * np.sin(phase + rng.uniform(0, 0.3, model.dof)) * 0.5)
        position, rotation = solver.pose(q_true)
        q, error, _, converged, _ = solver.ik(pin.SE3(rotation, position), q_prev)
        assert converged, (robot, step, error)
        assert np.linalg.norm(solver.pose(q)[0] - position) < 1e-4, (robot, step)
        assert not model.limit_violations(q).any()
        q_prev = q


@pytest.mark.parametrize("robot", ROBOTS)
def test_limits_hold_on_every_frame_for_every_method(short_results, robot: str) -> None:  # noqa: ANN001
    result = short_results[robot]
    model = load_card(robot).model
    for method in ("ik", "jam", "imk"):
        q = result.method(method).q
        assert q.shape == (60, model.dof)
        assert not model.limit_violations(q).any()
        assert result.metrics()[method]["limit_violations"] == 0


def test_results_are_deterministic_and_survive_a_save(short_demo, short_results, tmp_path: Path) -> None:  # noqa: ANN001
    again = retarget(short_demo, "mh5")
    first = short_results["mh5"]
    for method in ("ik", "jam", "imk"):
        np.testing.assert_array_equal(again.method(method).q, first.method(method).q)
    loaded = RetargetResult.load(first.save(tmp_path / "mh5.npz"))
    np.testing.assert_array_equal(loaded.imk.q, first.imk.q)
    np.testing.assert_array_equal(loaded.q_target, first.q_target)
    assert loaded.correspondence == first.correspondence and loaded.joint_names == first.joint_names
    assert loaded.metrics() == {
        k: {**v, "ms_per_frame": loaded.metrics()[k]["ms_per_frame"]} for k, v in first.metrics().items()
    }


def test_zero_mask_and_axis_signs(short_results) -> None:  # noqa: ANN001
    nao = short_results["nao"]
    assert nao.mask.tolist() == [True, True, True, True, False]  # RWristYaw has no human counterpart
    np.testing.assert_array_equal(nao.q_target[:, 4], 0.0)
    mh5 = short_results["mh5"]
    joint_u = mh5.joint_names.index("joint_u")
    assert not mh5.mask[joint_u]
    assert mh5.signs[mh5.joint_names.index("joint_r")] == -1.0  # axis (-1, 0, 0) against the human's +x


@pytest.fixture(scope="module")
def paper_results(short_demo):  # noqa: ANN001, ANN201
    return {robot: retarget(short_demo, robot, RetargetParams(solver="paper")) for robot in ROBOTS}


def test_imk_lies_between_ik_and_jam_in_joint_space(paper_results) -> None:  # noqa: ANN001
    """Algorithm 1 moves from q_IK toward q_target and stops short of it (the paper's solver)."""
    for robot, result in paper_results.items():
        m = result.metrics()
        assert m["jam"]["joint_error"] <= m["imk"]["joint_error"] + 1e-9 <= m["ik"]["joint_error"] + 1e-6, (
            robot
        )


@pytest.mark.parametrize("robot", ["amir", "lbr"])
def test_free_joint_inertia_stops_the_free_joints_jumping(short_demo, paper_results, robot: str) -> None:  # noqa: ANN001
    """Without it, AMIR's wrist and the iiwa's A5/A7 (aligned at the wrist singularity) jump by more
    than 0.2 rad between frames of a smooth circle; pulled toward the previous frame they move less
    than 0.05 rad per frame, every frame converges and the path keeps more shape than JAM's."""
    loose = paper_results[robot]
    held = retarget(short_demo, robot, RetargetParams(imk=IMKParams(free_joint_inertia=0.01), solver="paper"))
    free = ~held.mask
    assert np.abs(np.diff(loose.imk.q[:, free], axis=0)).max() > 0.2
    assert np.abs(np.diff(held.imk.q[:, free], axis=0)).max() < 0.05
    assert np.abs(np.diff(held.imk.q, axis=0)).max() < 0.1
    metrics = held.metrics()
    assert metrics["imk"]["unconverged_frames"] == 0
    assert metrics["imk"]["shape_error"] < metrics["jam"]["shape_error"]
    assert metrics["imk"]["limit_violations"] == 0


def test_free_joint_inertia_leaves_a_fully_corresponding_chain_alone(short_demo) -> None:  # noqa: ANN001
    """Every joint of the human twin corresponds to a human joint, so there is nothing to hold."""
    twin = RobotCard(
        "human_twin",
        Path("human_arm_5dof.urdf"),
        "torso",
        "wrist",
        kind="human",
        human_spec=short_demo.motion.spec,
    )
    plain = retarget(short_demo, twin, RetargetParams(solver="paper"))
    held = retarget(short_demo, twin, RetargetParams(imk=IMKParams(free_joint_inertia=0.01), solver="paper"))
    np.testing.assert_array_equal(held.imk.q, plain.imk.q)


def test_nao_keeps_the_circle_with_all_three_methods() -> None:
    demo = load_demonstration(bundled_demo(), DemonstrationOptions())
    m = retarget(demo, "nao").metrics()
    assert max(m[method]["shape_error"] for method in ("ik", "jam", "imk")) < 0.2


def test_retarget_command_writes_results_metrics_figures_and_recording(tmp_path: Path) -> None:
    demo = tmp_path / "demo"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "lerobot_xekbc.cli.main",
            "make-demo",
            str(demo),
            "--frames",
            "30",
            "--laps",
            "0.3",
        ],
        check=True,
        capture_output=True,
    )
    out = tmp_path / "out"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "lerobot_xekbc.cli.main",
            "retarget",
            str(demo),
            "--robot",
            "nao",
            "--robot",
            "lbr",
            "--out",
            str(out),
            "--imk-solver",
            "paper",
            "--imk",
            "max_outer=5",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["params"]["imk"]["max_outer"] == 5
    for robot in ("nao", "lbr"):
        for method in ("ik", "jam", "imk"):
            entry = metrics["robots"][robot][method]
            assert {
                "shape_error",
                "joint_error",
                "limit_violations",
                "unconverged_frames",
                "ms_per_frame",
            } <= set(entry)
        assert (out / f"{robot}.npz").is_file()
    for figure in ("ee_trajectories.png", "joint_angles.png"):
        assert (out / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    frames = entity_frames(out / "retargeting.rrd")
    assert len(frames["/world/robots/lbr/arm/iiwa_link_4"]) == 30
    assert len(frames["/world/human/skeleton/keypoints"]) == 30
    for trail in ("target", "ik", "jam", "imk"):
        assert f"/world/robots/nao/trails/{trail}" in frames
    assert any(path.startswith("/world/robots/nao/arm/RBicep/visual_") for path in frames)
    assert len(frames["/plots/lbr/imk/iiwa_joint_1"]) == 30


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--robot", "walle"), "unknown robot 'walle'"),
        (("--robot", "nao", "--imk", "eta=1"), "unknown key 'eta'"),
        (("--robot", "nao", "--imk", "eta"), "expected KEY=VALUE"),
    ],
)
def test_retarget_command_refuses_bad_arguments(tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "lerobot_xekbc.cli.main",
            "retarget",
            str(bundled_demo()),
            "--out",
            str(tmp_path / "o"),
            *args,
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


@pytest.fixture(scope="module")
def demo_results():  # noqa: ANN201
    demo = load_demonstration(bundled_demo(), DemonstrationOptions())
    return {robot: retarget(demo, robot) for robot in ROBOTS}


@pytest.mark.parametrize("robot", ["amir", "mh5", "lbr"])
def test_trajectory_imk_keeps_the_circle_and_moves_toward_the_human_angles(demo_results, robot: str) -> None:  # noqa: ANN001
    """On the bundled circle the trajectory solver draws a circle (similarity-invariant shape error
    at most 0.1, where JAM's is above 0.4), closer to the human's angles than IK (the joint terms)
    on the arms whose joint targets lie inside their limits."""
    m = demo_results[robot].metrics()
    assert m["imk"]["similarity_shape_error"] <= 0.10
    assert m["jam"]["similarity_shape_error"] > 0.4
    if robot != "amir":  # AMIR's joint targets lie beyond its limits: its joint error is level with IK's
        assert m["imk"]["joint_error"] < m["ik"]["joint_error"]


@pytest.mark.parametrize("robot", ROBOTS)
def test_trajectory_imk_motion_is_executable(demo_results, robot: str) -> None:  # noqa: ANN001
    """Inside the position and speed limits, no self-collision, no floor, every frame converged."""
    from lerobot_xekbc.retarget.executability import infeasibilities

    result = demo_results[robot]
    m = result.metrics()["imk"]
    assert infeasibilities(result, "imk") == []
    assert m["limit_violations"] == 0 and m["unconverged_frames"] == 0
    assert m["peak_speed_over_limit"] <= 1.0 + 1e-6
    assert m["self_collision_frames"] == 0 and m.get("floor_frames", 0) == 0
    # No per-frame jump: no joint moves more than its speed limit allows in one frame.
    assert m["largest_step_rad"] <= float(result.velocity_limit.max()) / result.fps + 1e-9


@pytest.mark.parametrize("count", [1, 3])
def test_the_figures_take_any_number_of_robots(demo_results, tmp_path: Path, count: int) -> None:  # noqa: ANN001
    """An odd number of robots leaves grid cells empty (the main job retargets five)."""
    from lerobot_xekbc.retarget.figures import plot_joint_angles, plot_trajectories

    results = list(demo_results.values())[:count]
    for plot in (plot_trajectories, plot_joint_angles):
        path = plot(results, tmp_path / f"{plot.__name__}_{count}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
