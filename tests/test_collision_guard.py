"""The collision guard on the bundled robots' own collision models: a target into the floor or into
the robot comes back clear and inside the limits, a clear one goes out bit for bit, and both the
simulated rollout and the LeRobot robot send what the guard returns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sim_fixtures import joint_path_reference

from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.card_collision import collision_model
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M, CollisionGuard, card_guard

SEARCHED = 4000  # configurations drawn around the home pose when searching for a kind of contact


def contact_targets(card: RobotCard, kind: str, count: int = 4, seed: int = 0) -> list[np.ndarray]:
    """Configurations inside the limits, drawn around the home pose, that put the arm at least 5 mm
    into the floor (``kind="floor"``, clear of itself) or into itself (``"self"``, clear of the floor)."""
    collision = collision_model(card)
    rng = np.random.default_rng(seed)
    model = card.model
    found = []
    for _ in range(SEARCHED):
        q = model.clip(card.home_q + rng.normal(0.0, 0.8, model.dof))
        report = collision.clearance(q[None])
        into, other = (
            (report.floor_distance[0], report.self_distance[0])
            if kind == "floor"
            else (report.self_distance[0], report.floor_distance[0])
        )
        if into < -0.005 and other > DEFAULT_MARGIN_M:
            found.append(q)
            if len(found) == count:
                return found
    raise AssertionError(f"{card.name}: no configuration into the {kind} in {SEARCHED} draws")


def assert_executable(card: RobotCard, q: np.ndarray, tolerance: float = 1e-12) -> None:
    """``q`` keeps the guard's margin and the joint limits (within ``tolerance``, in m and rad)."""
    report = collision_model(card).clearance(np.asarray(q)[None])
    assert report.min_clearance >= DEFAULT_MARGIN_M - tolerance, (card.name, report)
    model = card.model
    assert (q >= model.lower - tolerance).all() and (q <= model.upper + tolerance).all(), card.name


@pytest.mark.parametrize(("robot", "kind"), [("mh5", "floor"), ("amir", "floor"), ("lbr", "self")])
def test_a_target_into_the_floor_or_the_robot_comes_back_clear_and_near(robot: str, kind: str) -> None:
    card = load_card(robot)
    guard = card_guard(card, fps=30.0)
    for target in contact_targets(card, kind):
        result = guard(card.home_q, target)
        assert result.changed and result.clear
        assert_executable(card, result.q)
        # nearer the commanded target than staying where the arm is
        assert np.linalg.norm(result.q - target) < np.linalg.norm(card.home_q - target)


def test_a_clear_target_goes_out_bit_for_bit_after_one_query(monkeypatch: pytest.MonkeyPatch) -> None:
    card = load_card("mh5")
    guard = card_guard(card, fps=30.0)
    collision = guard.collision
    rng = np.random.default_rng(1)

    def no_distances(*args: object) -> None:
        raise AssertionError("a clear target needs no distances")

    monkeypatch.setattr(collision, "active_rows", no_distances)
    monkeypatch.setattr(collision, "distances", no_distances)
    checked = 0
    while checked < 20:
        target = card.model.clip(card.home_q + rng.normal(0.0, 0.3, card.model.dof))
        if collision.near(target, 2 * DEFAULT_MARGIN_M):
            continue
        result = guard(card.home_q, target)
        assert not result.changed and result.clear
        assert result.q.tobytes() == target.tobytes()
        checked += 1


def test_when_the_steps_fail_the_largest_clear_fraction_of_the_step_is_sent() -> None:
    card = load_card("mh5")
    collision = collision_model(card)

    class Failing(CollisionGuard):
        def _pushed_out(self, target, low, high):  # noqa: ANN001, ANN202
            return target, False

    guard = Failing(collision, card.model.lower, card.model.upper)
    target = contact_targets(card, "floor", count=1)[0]
    result = guard(card.home_q, target)
    assert result.changed and result.clear
    fraction = (result.q - card.home_q) / (target - card.home_q)
    assert np.allclose(fraction, fraction[0]) and 0.0 < fraction[0] < 1.0
    assert_executable(card, result.q)
    # a little farther along the step is not clear: the fraction is the largest the bisection finds
    assert not guard.is_clear(card.home_q + (fraction[0] + 2.0**-9) * (target - card.home_q))


def floor_ramp(card: RobotCard, steps: int = 30):  # noqa: ANN201
    """A radian episode at 30 fps whose actions ramp from the home pose to a target into the floor."""
    target = contact_targets(card, "floor", count=1)[0]
    return joint_path_reference(
        card, card.home_q + np.linspace(0.0, 1.0, steps + 1)[:, None] * (target - card.home_q)
    )


def test_a_rollout_sends_guarded_targets_and_reports_the_commanded_ones() -> None:
    from lerobot_xekbc.sim.controllers import ReplayController
    from lerobot_xekbc.sim.metrics import target_clearance
    from lerobot_xekbc.sim.rollout import run_rollout
    from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

    card = load_card("mh5")
    reference = floor_ramp(card)
    figures = {}
    for guard in (False, True):
        with ArmSimulation(card, SimParams(fps=30.0)) as sim:
            rollout = run_rollout(sim, reference, ReplayController(reference), progress=False, guard=guard)
        figures[guard] = target_clearance(rollout, collision_model(card))
        np.testing.assert_array_equal(rollout.commanded, reference.actions)
    off, on = figures[False], figures[True]
    assert off["target_floor_frames"] > 0 and not off["collision_guard"] and off["guard_changed_targets"] == 0
    assert on["collision_guard"] and on["guard_changed_targets"] > 0
    assert on["target_floor_frames"] == 0 and on["target_self_collision_frames"] == 0
    assert on["target_min_clearance_m"] >= DEFAULT_MARGIN_M - 1e-9
    assert on["commanded_floor_frames"] == off["target_floor_frames"]


def recording(step, sent: list):  # noqa: ANN001, ANN201
    """``step`` that first keeps every target it is given in ``sent``."""

    def step_and_keep(target: np.ndarray) -> np.ndarray:
        sent.append(np.array(target, float))
        return step(target)

    return step_and_keep


def test_the_lerobot_eval_env_sends_guarded_targets(monkeypatch: pytest.MonkeyPatch) -> None:
    import lerobot_xekbc.envs.pybullet_env as pybullet_env

    card = load_card("mh5")
    reference = floor_ramp(card)
    monkeypatch.setattr(pybullet_env, "load_reference", lambda root, episode: reference)
    collision = collision_model(card)
    for guard in (False, True):
        env = pybullet_env.XekbcPyBulletEnv("mh5", "unused", render_mode=None, collision_guard=guard)
        sent: list[np.ndarray] = []
        monkeypatch.setattr(env.sim, "step", recording(env.sim.step, sent))
        try:
            env.reset()
            changed = [env.step(action)[4]["guard_changed"] for action in reference.actions]
        finally:
            env.close()
        report = collision.clearance(np.array(sent))
        if guard:
            assert any(changed) and report.floor_frames == 0
            assert report.min_clearance >= DEFAULT_MARGIN_M - 1e-9
        else:
            assert not any(changed) and report.floor_frames > 0


def _so101(tmp_path: Path, **config: object):  # noqa: ANN202
    from lerobot.robots import RobotConfig
    from lerobot.robots.utils import make_robot_from_config

    import lerobot_robot_xekbc  # noqa: F401  (registers xekbc_sim)

    config_class = RobotConfig.get_choice_class("xekbc_sim")
    return make_robot_from_config(
        config_class(calibration_dir=tmp_path / "calibration", card="so101", **config)
    )


def test_the_simulated_so101_guards_a_goal_into_the_table_in_degrees(tmp_path: Path) -> None:
    card = load_card("so101")
    target = contact_targets(card, "floor", count=1)[0]
    for guarded in (True, False):
        robot = _so101(tmp_path, collision_guard=guarded)
        robot.connect()
        try:
            arm = robot.motors.arm_names
            goal = dict(zip(arm, robot.motors.arm_values(target).tolist(), strict=True))
            sent = robot.send_action(goal)
            sent_q = robot.motors.chain_angles(np.array([sent[name] for name in arm]))
            if guarded:
                assert sent != goal
                assert_executable(card, sent_q, 1e-9)  # through degrees and back
                assert robot.log.steps[-1]["sent"] == sent
            else:
                assert sent == goal
                assert collision_model(card).clearance(sent_q[None]).floor_frames == 1
        finally:
            robot.disconnect()
