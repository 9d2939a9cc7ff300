"""The policy's post-processor keeps its targets out of the floor and of the robot: real cards'
collision models (Pinocchio), real LeRobot datasets and processor save/load. A target into the floor
comes back clear and inside the limits (in rad for ``mh5``, in the SO-101's degrees for ``so101``), a
clear one passes bit for bit, the step survives ``save_pretrained`` and LeRobot's loader, and the
simulator's and the LeRobot robot's own guards pass what it sends unchanged."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from policy_fixtures import small_config
from test_collision_guard import contact_targets

from lerobot_xekbc.datasets import read_info
from lerobot_xekbc.datasets.reader import DatasetInfo
from lerobot_xekbc.kinematics.card_collision import collision_model
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M, card_guard
from lerobot_xekbc.kinematics.lerobot_units import card_units
from lerobot_xekbc.policy.collision_guard_step import CollisionGuardStep
from lerobot_xekbc.policy.processor_steps import JointTargetStep, StateCacheStep
from lerobot_xekbc.policy.processor_xekbc_ibc import collision_guard_step, make_xekbc_ibc_pre_post_processors

FPS = 30
FRAMES = 20


def write_card_dataset(root: Path, card: RobotCard) -> Path:
    """Two short episodes around ``card``'s home pose in its datasets' units, with the provenance
    ``xekbc build-dataset`` writes (robot name, ``[lerobot]`` table, chain and limits)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    units = card_units(card)
    model = card.model
    vector = {"dtype": "float32", "shape": (units.size,), "names": list(units.names)}
    features = {"observation.state": vector, "action": dict(vector)}
    dataset = LeRobotDataset.create(f"local/{card.name}_guard", FPS, features, root=root, use_videos=False)
    t = np.arange(FRAMES + 1)[:, None]
    for episode in range(2):
        q = card.home_q + 0.05 * np.sin(0.2 * t + episode + np.arange(model.dof))
        values = units.from_chain(q, 50.0).astype(np.float32)
        for i in range(FRAMES):
            dataset.add_frame({"observation.state": values[i], "action": values[i + 1], "task": "reach"})
        dataset.save_episode()
    dataset.finalize()

    def finite(v: np.ndarray) -> list[float | None]:
        return [float(x) if math.isfinite(x) else None for x in v]

    provenance = {
        "robot": {"name": card.name},
        "lerobot": None if card.lerobot is None else card.lerobot.to_dict(),
        "joint_names": list(model.joint_names),
        "joint_limits": {
            "lower": finite(model.lower),
            "upper": finite(model.upper),
            "velocity": finite(model.velocity_limit),
        },
    }
    (root / "meta" / "xekbc.json").write_text(json.dumps(provenance))
    return root


@pytest.fixture(scope="module")
def datasets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A small dataset of ``mh5`` (rad) and of ``so101`` (degrees and a 0..100 gripper)."""
    folder = tmp_path_factory.mktemp("guarded")
    return {name: write_card_dataset(folder / name, load_card(name)) for name in ("mh5", "so101")}


def processors(root: Path, **options: object):  # noqa: ANN202
    """The config and the pre/post-processors of a new (untrained) policy for the dataset at ``root``."""
    info = read_info(root)
    config = small_config(info.meta, **options)
    pre, post = make_xekbc_ibc_pre_post_processors(config, info.meta.stats, info.meta)
    return config, pre, post


def normalised_step(post, state: torch.Tensor, target: torch.Tensor) -> torch.Tensor:  # noqa: ANN001
    """The policy output (normalised joint step) whose absolute target is ``target`` from ``state``."""
    step = next(s for s in post.steps if isinstance(s, JointTargetStep))
    return step.normaliser(state).step(target - state)


def act(pre, post, state: np.ndarray, target: np.ndarray) -> torch.Tensor:  # noqa: ANN001
    """The post-processor's targets (B, A) for states and commanded targets (B, A), dataset units."""
    state_t = torch.as_tensor(np.atleast_2d(state), dtype=torch.float32)
    target_t = torch.as_tensor(np.atleast_2d(target), dtype=torch.float32)
    pre({"observation.state": state_t})
    return post(normalised_step(post, state_t, target_t))


def floor_pairs(card: RobotCard, count: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
    """(present, commanded) chain configurations: the present one clear, on the way from the home
    pose to a configuration into the floor, the commanded one at most one frame's travel (at the speed
    limits, what the speed clip lets through) farther along it and into the floor."""
    guard = card_guard(card)
    collision = collision_model(card)
    reach = 0.9 * np.asarray(card.model.velocity_limit, float) / FPS
    assert guard.is_clear(card.home_q)
    pairs = []
    for target in contact_targets(card, "floor", count=12):
        clear, into = 0.0, 1.0
        for _ in range(30):
            middle = 0.5 * (clear + into)
            clear, into = (
                (middle, into)
                if guard.is_clear(card.home_q + middle * (target - card.home_q))
                else (clear, middle)
            )
        present = card.home_q + clear * (target - card.home_q)
        commanded = present + np.clip(target - present, -reach, reach)
        if collision.clearance(commanded[None]).floor_distance[0] < -0.001:
            pairs.append((present, commanded))
        if len(pairs) == count:
            return pairs
    raise AssertionError(f"{card.name}: no floor target one frame away from a clear configuration")


def chain(card: RobotCard, values: torch.Tensor | np.ndarray) -> np.ndarray:
    """Chain angles of dataset values, as the robot and the simulator convert them."""
    return card_units(card).to_chain(np.asarray(values, float))


def assert_clear(card: RobotCard, q: np.ndarray) -> None:
    """``q`` inside the card's limits and at least the margin from the floor and between links."""
    report = collision_model(card).clearance(np.asarray(q)[None])
    assert report.min_clearance >= DEFAULT_MARGIN_M, (card.name, report)
    assert np.all(q >= card.model.lower) and np.all(q <= card.model.upper), card.name


def guarded_and_bare(datasets: dict[str, Path], robot: str):  # noqa: ANN201
    """A robot's card, its units, and the processors of its dataset with the guard and without."""
    card = load_card(robot)
    _, pre, post = processors(datasets[robot])
    _, bare_pre, unguarded = processors(datasets[robot], collision_guard=False)
    return card, card_units(card), (pre, post), (bare_pre, unguarded)


@pytest.mark.parametrize("robot", ["mh5", "so101"])
def test_a_target_into_the_floor_comes_back_clear_and_inside_the_limits(
    datasets: dict[str, Path], robot: str
) -> None:
    card, units, (pre, post), (bare_pre, unguarded) = guarded_and_bare(datasets, robot)
    assert any(isinstance(s, CollisionGuardStep) for s in post.steps)
    for present, target in floor_pairs(card):
        state, commanded = units.from_chain(present, 40.0), units.from_chain(target, 60.0)
        out = act(pre, post, state, commanded)
        assert out.dtype == torch.float32 and out.shape == (1, units.size)
        raw = act(bare_pre, unguarded, state, commanded)
        assert collision_model(card).clearance(chain(card, raw)).floor_frames == 1  # the policy's own
        assert_clear(card, chain(card, out[0]))
        if units.gripper_index is not None:  # degrees, and the gripper untouched
            assert units.label == "degrees"
            assert out[0, units.gripper_index].item() == raw[0, units.gripper_index].item()


def test_a_clear_target_passes_bit_for_bit_and_a_batch_is_guarded_row_by_row(
    datasets: dict[str, Path],
) -> None:
    card, units, (pre, post), (bare_pre, unguarded) = guarded_and_bare(datasets, "so101")
    assert not any(isinstance(s, CollisionGuardStep) for s in unguarded.steps)
    present, target = floor_pairs(card, count=1)[0]
    home = units.from_chain(card.home_q, 30.0)
    toward = units.from_chain(card.home_q + 0.05, 30.0)
    states = np.stack((home, units.from_chain(present, 30.0)))
    targets = np.stack((toward, units.from_chain(target, 30.0)))
    out, raw = act(pre, post, states, targets), act(bare_pre, unguarded, states, targets)
    assert out[0].numpy().tobytes() == raw[0].numpy().tobytes()  # clear: bit for bit
    assert not torch.equal(out[1], raw[1])
    assert_clear(card, chain(card, out[1]))


def test_the_step_survives_save_pretrained_and_lerobots_loader(
    datasets: dict[str, Path], tmp_path: Path
) -> None:
    from lerobot.policies.factory import make_pre_post_processors

    card = load_card("mh5")
    config, pre, post = processors(datasets["mh5"], collision_margin=0.01)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "policy_postprocessor.json").read_text())
    entry = next(s for s in saved["steps"] if s.get("registry_name") == "xekbc_collision_guard")
    assert entry["config"] == {"robot": "mh5", "margin": 0.01, "fps": float(FPS), "active": True}
    loaded_pre, loaded_post = make_pre_post_processors(config, pretrained_path=str(tmp_path))
    step = next(s for s in loaded_post.steps if isinstance(s, CollisionGuardStep))
    assert isinstance(step.relative_step, StateCacheStep) and step.relative_step in loaded_pre.steps
    present, target = floor_pairs(card, count=1)[0]
    out = act(loaded_pre, loaded_post, present, target)
    np.testing.assert_array_equal(out.numpy(), act(pre, post, present, target).numpy())
    report = collision_model(card).clearance(out.numpy().astype(float))
    assert report.min_clearance >= 0.01


@pytest.mark.parametrize("robot", ["mh5", "so101"])
def test_the_simulators_and_the_robots_guards_pass_a_guarded_target_unchanged(
    datasets: dict[str, Path], robot: str
) -> None:
    from lerobot_robot_xekbc.motors import MotorMap
    from lerobot_xekbc.sim.boundary import UnitsBoundary

    card = load_card(robot)
    units = card_units(card)
    guard = card_guard(card, DEFAULT_MARGIN_M, FPS)
    motors = MotorMap(card)
    _, pre, post = processors(datasets[robot])
    for present, target in floor_pairs(card):
        state = units.from_chain(present, 40.0)
        sent = act(pre, post, state, units.from_chain(target, 60.0))[0].numpy().astype(float)
        boundary = UnitsBoundary(units)  # run_rollout: action to chain target, then the guard
        boundary.reset(state)
        assert not guard(present, boundary.command(sent)).changed
        goal = dict(zip(motors.arm_names, (float(v) for v in sent[units.arm_columns]), strict=True))
        arm = motors.chain_angles(np.array([goal[name] for name in motors.arm_names]))  # XekbcSim
        assert not guard(present, arm).changed


@pytest.mark.parametrize("robot", ["mh5", "so101"])
def test_guarded_targets_stay_clear_after_rounding_to_float32(robot: str) -> None:
    """Targets pushed out of the floor, rounded to float32 in the dataset's units and converted back
    as the robot converts them, are ones the robot's guard sends unchanged."""
    card = load_card(robot)
    units = card_units(card)
    step = CollisionGuardStep(robot=robot, fps=float(FPS))
    guard = card_guard(card, DEFAULT_MARGIN_M, FPS)
    state = torch.as_tensor(units.from_chain(card.home_q, 10.0)[None], dtype=torch.float32)
    for target in contact_targets(card, "floor", count=40, seed=3):
        action = torch.as_tensor(units.from_chain(target, 10.0)[None], dtype=torch.float32)
        sent = step.guarded(action, state)
        assert sent.dtype == torch.float32 and not torch.equal(sent, action)
        assert not guard(card.home_q, chain(card, sent[0])).changed


def test_the_guard_is_built_when_the_processors_are_reset_not_on_the_first_action() -> None:
    """LeRobot's rollout resets the processors before an episode: the step builds its guard then."""
    step = CollisionGuardStep(robot="mh5", fps=float(FPS))
    assert not step._built
    step.reset()
    assert step._built and step._guard is not None
    idle = CollisionGuardStep(robot="mh5", fps=float(FPS), active=False)
    idle.reset()
    assert not idle._built


def test_no_step_without_one_robot_with_collision_geometry(datasets: dict[str, Path]) -> None:
    info = read_info(datasets["mh5"])
    config = small_config(info.meta)
    cache = StateCacheStep(enabled=False)
    assert collision_guard_step(config, info, cache) is not None
    merged = {**info.provenance, "cross_embodiment": {"robots": {"mh5": {}, "lbr": {}}}}
    assert (
        collision_guard_step(config, DatasetInfo(info.root, info.repo_id, info.meta, merged), cache) is None
    )
    unknown = {**info.provenance, "robot": {"name": "not_a_card"}}
    assert (
        collision_guard_step(config, DatasetInfo(info.root, info.repo_id, info.meta, unknown), cache) is None
    )
    assert collision_guard_step(config, None, cache) is None
    off = small_config(info.meta, collision_guard=False)
    assert collision_guard_step(off, info, cache) is None


@pytest.mark.parametrize("margin", [-0.001, float("nan"), float("inf")])
def test_the_margin_is_checked_by_name(datasets: dict[str, Path], margin: float) -> None:
    with pytest.raises(ValueError, match="collision_margin"):
        small_config(read_info(datasets["mh5"]).meta, collision_margin=margin)


def test_sim_eval_applies_its_own_guard_unless_asked_to_keep_the_policys(
    datasets: dict[str, Path], tmp_path: Path
) -> None:
    from lerobot_xekbc.policy.modeling_xekbc_ibc import XekbcIBCPolicy
    from lerobot_xekbc.sim.controllers import PolicyController

    config, pre, post = processors(datasets["mh5"])
    XekbcIBCPolicy(config).save_pretrained(tmp_path)
    pre.save_pretrained(tmp_path)
    post.save_pretrained(tmp_path)
    for keep in (False, True):
        controller = PolicyController(tmp_path, policy_guard=keep)
        steps = [s for s in controller.post.steps if isinstance(s, CollisionGuardStep)]
        assert len(steps) == 1 and steps[0].active is keep
