"""Recordings open on the right view and draw every method and robot in its own colour: the palette,
the framed 3D views, and the simulation recording read back from its .rrd file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from rrd_blueprints import blueprint_count, series_style, views

from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.sim.figures import plot_energy
from lerobot_xekbc.sim.recording import record_rollout
from lerobot_xekbc.sim.rollout import Rollout
from lerobot_xekbc.viz.palette import (
    EMBODIMENT_COLORS,
    OTHER_ROBOT_COLORS,
    embodiment_color,
    method_color,
    mpl,
    series_color,
)
from lerobot_xekbc.viz.views import FIELD_OF_VIEW_DEG, eye_controls, facing

METHODS = ("human", "ik", "jam", "imk", "reference", "rollout")
ROBOTS = ("human", "nao", "amir", "mh5", "lbr")


def _eye(controls) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    position = np.array(controls.position.as_arrow_array().to_pylist()[0], float)
    target = np.array(controls.look_target.as_arrow_array().to_pylist()[0], float)
    return position, target


def _max_angle_deg(points: np.ndarray, position: np.ndarray, target: np.ndarray) -> float:
    """The largest angle between the eye's line of sight and the direction to a point."""
    sight = (target - position) / np.linalg.norm(target - position)
    rays = points - position
    cosines = rays @ sight / np.linalg.norm(rays, axis=1)
    return float(np.degrees(np.arccos(np.clip(cosines, -1, 1))).max())


def test_methods_and_robots_each_have_their_own_colour() -> None:
    assert len({method_color(m) for m in METHODS}) == len(METHODS)
    assert len({embodiment_color(r) for r in ROBOTS}) == len(ROBOTS)
    assert method_color("target") == method_color("human") == embodiment_color("human")
    assert method_color("IMK") == method_color("imk")
    with pytest.raises(KeyError, match="no colour for method 'dmp'"):
        method_color("dmp")
    assert embodiment_color("my_arm") == embodiment_color("my_arm") in OTHER_ROBOT_COLORS
    assert embodiment_color("my_arm") not in EMBODIMENT_COLORS.values()
    assert mpl((255, 0, 51)) == (1.0, 0.0, 0.2)
    shades = {(r, m): series_color(r, m) for r in ROBOTS[1:] for m in ("ik", "jam", "imk")}
    assert len(set(shades.values())) == len(shades)  # every robot's every method apart in a shared plot
    assert series_color("nao", "imk") == embodiment_color("nao")
    assert series_color("human", "human") == embodiment_color("human")


finite = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    arrays(float, st.tuples(st.integers(1, 30), st.just(3)), elements=finite),
    arrays(float, (3,), elements=st.floats(-1, 1)).filter(lambda d: np.linalg.norm(d) > 0.1),
)
def test_the_eye_sees_every_point_it_is_framed_on(points: np.ndarray, direction: np.ndarray) -> None:
    position, target = _eye(eye_controls(points, direction))
    assert np.allclose(target, (points.min(axis=0) + points.max(axis=0)) / 2, atol=1e-5)
    assert _max_angle_deg(points, position, target) <= FIELD_OF_VIEW_DEG / 2 + 1e-3
    offset = position - target
    assert np.allclose(offset / np.linalg.norm(offset), direction / np.linalg.norm(direction), atol=1e-5)


def test_the_view_faces_a_circle_from_the_side_away_from_the_arm() -> None:
    angle = np.linspace(0, 2 * np.pi, 40)
    circle = np.stack([np.full_like(angle, -0.5), 0.1 * np.cos(angle), 0.3 + 0.1 * np.sin(angle)], axis=1)
    direction = facing(circle, base=np.zeros(3))
    assert direction[0] < -0.6 and direction[2] > 0.2  # in front of the circle (-x side), from above
    assert facing(circle, base=np.array([-1.0, 0.0, 0.0]))[0] > 0.6
    assert np.isclose(np.linalg.norm(direction), 1.0)


@pytest.fixture()
def nao_recording(tmp_path: Path) -> tuple[Path, np.ndarray]:
    card = load_card("nao")
    model = card.model
    phase = np.linspace(0, 2 * np.pi, 61)
    span = 0.25 * (model.upper - model.lower)
    q = np.clip(np.array(card.home_q) + np.outer(np.sin(phase), span), model.lower, model.upper)
    positions = np.array([model.fk(row).position for row in q])
    rollout = Rollout(
        q=q, targets=q[1:], positions=positions, peak_speed=np.zeros(model.dof), fps=30.0, controller="test"
    )
    path = record_rollout(
        tmp_path / "sim_eval.rrd",
        model,
        rollout,
        positions + 0.01,
        energy=np.linspace(0.0, 1.0, len(q)),
        reference_energy=np.linspace(1.0, 0.0, len(q)),
    )
    joints = np.concatenate([model.joint_origins(row) for row in q])
    return path, joints


def test_the_simulation_recording_opens_on_the_robot_and_colours_reference_and_rollout_apart(
    nao_recording,  # noqa: ANN001
) -> None:
    path, joints = nao_recording
    assert blueprint_count(path) == 1
    found = views(path)
    scene = [v for v in found if v.kind == "3D"]
    assert len(scene) == 1 and scene[0].origin == "world" and scene[0].eye_position is not None
    assert np.allclose(scene[0].eye_up, [0, 0, 1])
    # every joint of the arm, at every frame, is inside the opening view, and the arm fills it
    angle = _max_angle_deg(joints, scene[0].eye_position, scene[0].eye_target)
    assert FIELD_OF_VIEW_DEG / 4 < angle <= FIELD_OF_VIEW_DEG / 2
    assert np.linalg.norm(scene[0].eye_position - scene[0].eye_target) < 1.0  # NAO's arm: not metres away
    series = {v.origin: v.name for v in found if v.kind == "TimeSeries"}
    assert set(series) == {"plots/ee_error_m", "plots/energy"}

    rollout, rollout_name = series_style(path, "plots/energy/rollout")
    reference, reference_name = series_style(path, "plots/energy/reference")
    assert rollout == method_color("rollout") and reference == method_color("reference")
    assert rollout != reference and rollout_name != reference_name
    assert series_style(path, "plots/ee_error_m")[0] == method_color("rollout")


def test_the_energy_figure_uses_the_recordings_colours(tmp_path: Path) -> None:
    import matplotlib.image

    energy = np.linspace(0.0, 1.0, 90)
    png = plot_energy("nao", energy, 30.0, tmp_path / "energy.png", reference=energy[::-1])
    pixels = (matplotlib.image.imread(png)[..., :3] * 255).round().reshape(-1, 3)
    for method in ("rollout", "reference"):
        assert (np.abs(pixels - method_color(method)).max(axis=1) <= 2).sum() > 50, method


def test_the_retargeting_recording_opens_one_view_per_embodiment_framed_on_its_motion(tmp_path: Path) -> None:
    from rrd_tools import column_values

    from lerobot_xekbc.demonstration import prepare
    from lerobot_xekbc.demonstration.synthetic import synthesize_demo
    from lerobot_xekbc.retarget import retarget
    from lerobot_xekbc.retarget.recording import record_retargeting

    demo = prepare(synthesize_demo("circle", frames=40, laps=0.5, seed=1).sequence)
    results = [retarget(demo, robot) for robot in ("nao", "amir", "mh5", "lbr")]
    path = record_retargeting(demo, results, tmp_path / "retargeting.rrd")
    assert blueprint_count(path) == 1
    scenes = {v.origin: v for v in views(path) if v.kind == "3D"}
    assert set(scenes) == {"world/human", *(f"world/robots/{r.robot}" for r in results)}
    keypoints = demo.sequence.keypoints
    body = keypoints[keypoints[..., 3] > 0][:, :3]
    human = scenes["world/human"]
    assert _max_angle_deg(body, human.eye_position, human.eye_target) <= FIELD_OF_VIEW_DEG / 2 + 0.5
    distance = {}
    for result in results:
        view = scenes[f"world/robots/{result.robot}"]
        model = load_card(result.robot).model
        arm = np.concatenate([model.joint_origins(q) for q in result.imk.q])  # in the robot's own frame
        angle = _max_angle_deg(
            np.concatenate((arm, result.imk.positions)), view.eye_position, view.eye_target
        )
        assert FIELD_OF_VIEW_DEG / 5 < angle <= FIELD_OF_VIEW_DEG / 2 + 0.5, result.robot
        distance[result.robot] = np.linalg.norm(view.eye_position - view.eye_target)
    assert distance["nao"] < 0.5 < distance["lbr"]  # each view scaled to its robot, not to the whole row
    for method in ("target", "ik", "jam", "imk"):
        packed = column_values(path, f"/world/robots/nao/trails/{method}", "LineStrips3D:colors")[0][0]
        assert ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255) == method_color(method)
