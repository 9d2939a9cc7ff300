"""Units everywhere: ``xekbc_ibc``, the PyBullet evaluator and the ``lerobot-eval`` env read an SO-101
dataset's degrees and gripper values and convert at one boundary (``DatasetUnits``).

The same 4-second demo is retargeted to three cards: ``so101`` (LeRobot's degrees from the calibrated
middle and its 0..100 gripper), ``so101_in_radians`` (the same ``[lerobot]`` table with
``units = "radians"``: the same motion, the same six entries, in rad) and ``so101_urdf`` (the table
removed: five URDF angles in rad, the path of every other card). Real LeRobot datasets, processors
and checkpoints, real PyBullet.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.datasets import read_frames, read_info
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.resources import bundled_demo

SEGMENT_S = ((0.0, 4.0),)
ARM = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
# A tiny schedule of the demo's energy (configs/train/xekbc_ibc_demo.json) that follows in PyBullet.
TINY = {
    "energy": "quadratic",
    "hidden_dim": 64,
    "num_layers": 2,
    "num_negatives": 64,
    "counter_examples": {"type": "model", "fraction": 0.5},
    "inference_samples": 128,
    "inference_iterations": 6,
    "state_noise_std": 0.01,
}
STEPS, BATCH, SEED = 150, 64, 1
# Degrees and radians give the same normalised values up to float32 rounding (the dataset stores
# float32 degrees): the two policies choose the same actions within ~1e-5 degrees and their rollouts
# stay within 1e-6 m of each other, until the sampling search breaks a near-tie between two of its
# candidates differently (measured: one pick 0.03 degrees apart at step 6, after which the closed
# loops drift up to 5 mm apart), or never. A units mistake is far larger: the state noise read as
# 0.01 degrees instead of 0.01 rad moves the rollout by 5-7 cm.
SAME_ACTION_DEG, SAME_ROLLOUT_M, AFTER_A_TIE_M = 1e-3, 1e-6, 1e-2


@pytest.fixture(scope="module")
def datasets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    """Each card's dataset root and card file (``so101``: the bundled card)."""
    folder = tmp_path_factory.mktemp("units")
    text = Path(load_card("so101").card_path).read_text()
    in_radians = folder / "so101_in_radians.toml"
    in_radians.write_text(
        text.replace('name = "so101"', 'name = "so101_in_radians"').replace(
            'units = "degrees"', 'units = "radians"'
        )
    )
    urdf = folder / "so101_urdf.toml"
    urdf.write_text(text.split("[lerobot]")[0].replace('name = "so101"', 'name = "so101_urdf"'))
    cards = {"so101": Path(load_card("so101").card_path), "so101_in_radians": in_radians, "so101_urdf": urdf}
    options = BuildOptions(progress=False, segments=SEGMENT_S)
    built = build_datasets([bundled_demo()], ["so101", str(in_radians), str(urdf)], folder / "data", options)
    return {name: (built.datasets[name], cards[name]) for name in cards}


def _policy(root: Path, seed: int = SEED, **options: object):  # noqa: ANN202
    """A new xekbc_ibc with processors fitted to the dataset at ``root`` (torch seeded first)."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    info = read_info(root)
    features = dataset_to_policy_features(info.meta.features)
    torch.manual_seed(seed)
    config = XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        device="cpu",
        inference_seed=0,
        **(TINY | options),
    )
    return PolicyWithProcessors.for_dataset(config, info.meta), info


def test_the_dataset_states_its_units_and_limits_in_them(datasets) -> None:  # noqa: ANN001
    from lerobot_xekbc.policy.normalisation import units_of

    degrees = units_of(read_info(datasets["so101"][0]))
    urdf = units_of(read_info(datasets["so101_urdf"][0]))
    assert degrees.label == "degrees" and degrees.joint_names == tuple(ARM) and degrees.size == 6
    assert urdf.radians and urdf.names == tuple(ARM) and urdf.size == 5
    lower, upper = degrees.limits()
    assert np.allclose(lower[:5], np.degrees(urdf.lower)) and np.allclose(upper[:5], np.degrees(urdf.upper))
    assert (lower[5], upper[5]) == (0.0, 100.0)
    frames = read_frames(read_info(datasets["so101"][0]), ("observation.state", "xekbc.q_imk"))
    q = degrees.to_chain(frames["observation.state"])
    assert np.allclose(q, frames["xekbc.q_imk"], atol=1e-6)
    assert np.allclose(degrees.from_chain(q, 0.0), frames["observation.state"], atol=1e-4)


def test_the_policys_statistics_and_noise_are_the_radian_twins_in_degrees(datasets) -> None:  # noqa: ANN001
    """Every statistic of the arm entries (ranges, velocity scale, steps, joint limits) is the URDF
    twin's times 180/pi, and the state noise (0.01 rad) is 0.573 degrees per arm entry and 1 of the
    gripper's 0..100; the gripper is clipped to 0..100."""
    from lerobot_xekbc.policy.processor_steps import StateNoiseStep

    degrees, _ = _policy(datasets["so101"][0])
    radians, _ = _policy(datasets["so101_urdf"][0])
    ours, twin = degrees.normaliser.statistics.state_dict(), radians.normaliser.statistics.state_dict()
    for name, value in ours.items():
        np.testing.assert_allclose(value.numpy()[:5], np.degrees(twin[name].numpy()), rtol=1e-5, err_msg=name)
    assert float(ours["joint_lower"][5]) == 0.0 and float(ours["joint_upper"][5]) == 100.0
    noise = next(s for s in degrees.pre.steps if isinstance(s, StateNoiseStep)).std
    assert np.allclose(noise, [np.degrees(0.01)] * 5 + [1.0])
    assert next(s for s in radians.pre.steps if isinstance(s, StateNoiseStep)).std == 0.01


def test_a_degree_target_near_a_limit_is_clipped_in_degrees(datasets) -> None:  # noqa: ANN001
    """shoulder_lift's upper limit is 1.745 rad = 100 degrees: a state of 99.5 degrees and the largest
    step the policy can take reach 100 degrees, not 1.745; the others keep their degree values.
    The clip alone: these targets put the arm into the table, out of which the collision guard that
    follows it would move them."""
    from lerobot_xekbc.policy.processor_steps import JointTargetStep

    policy, _ = _policy(datasets["so101"][0], collision_guard=False)
    q = torch.tensor([[10.0, 99.5, -30.0, 20.0, -60.0, 50.0]])
    policy.pre({"observation.state": q})
    largest = policy.post(torch.ones(1, 6))
    assert float(largest[0, 1]) == pytest.approx(100.0, abs=1e-3)
    statistics = policy.normaliser.statistics
    upper, limit = (
        statistics.joint_upper,
        statistics.step_limit,
    )  # limit: one frame at the speed limit, degrees
    step_high, step_low = (
        torch.minimum(statistics.step_high, limit),
        torch.maximum(statistics.step_low, -limit),
    )
    free = [0, 2, 3, 4]
    assert torch.allclose(largest[0, free], (q[0] + step_high)[free], atol=1e-4)
    assert (largest[0, free].abs() > 3.0).all()  # beyond every radian limit (at most 2.84)
    assert float(upper[1]) == pytest.approx(100.0, abs=1e-3)
    smallest = policy.post(-torch.ones(1, 6))
    assert torch.allclose(smallest[0, :5], (q[0] + step_low)[:5], atol=1e-4)
    clip = next(s for s in policy.post.steps if isinstance(s, JointTargetStep))
    assert clip.clip_to_joint_limits and clip.clip_to_speed_limits
    far = policy.normaliser.clip(torch.tensor([[500.0, 500.0, -500.0, 500.0, -500.0, 150.0]]))
    assert torch.allclose(far[0], torch.tensor([110.0, 100.0, -96.83, 95.0, -157.21, 100.0]), atol=0.01)


def test_the_simulator_replays_degrees_as_the_radian_twin(datasets) -> None:  # noqa: ANN001
    """sim-eval's replay of the degree dataset drives the same joints as the URDF twin's; the
    rollout's observations are the dataset's degrees, and the gripper, not simulated, reads back
    its commands."""
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval
    from lerobot_xekbc.sim.metrics import evaluation_steps

    quiet = {"record": False, "snapshots": False, "progress": False}
    out = datasets["so101"][0].parent.parent / "sim"
    degrees = sim_eval(None, datasets["so101"][0], out / "degrees", SimEvalOptions(**quiet))
    urdf_root, urdf_card = datasets["so101_urdf"]
    twin = sim_eval(None, urdf_root, out / "urdf", SimEvalOptions(robot=str(urdf_card), **quiet))
    np.testing.assert_allclose(degrees.rollout.q, twin.rollout.q, atol=1e-5)
    assert degrees.metrics["dataset_units"] == "degrees" and twin.metrics["dataset_units"] == "radians"
    assert degrees.metrics["ee_rmse_m"] == pytest.approx(twin.metrics["ee_rmse_m"], abs=1e-6)
    assert degrees.metrics["ee_rmse_m"] < 0.005
    observed = degrees.rollout.observations
    np.testing.assert_allclose(observed[:, :5], np.degrees(degrees.rollout.q), atol=1e-4)
    steps = evaluation_steps(119)  # the episode's 119 steps and half as many again
    assert np.all(observed[:, 5] == 0.0) and degrees.rollout.actions.shape == (steps, 6)
    saved = np.load(out / "degrees" / "rollout.npz")
    assert saved["observations"].shape == (steps + 1, 6) and saved["q"].shape == (steps + 1, 5)


def test_a_policy_trained_on_degrees_rolls_out_as_one_trained_on_radians(
    datasets,  # noqa: ANN001
    tmp_path: Path,
) -> None:
    """The same schedule and seed on the same motion in degrees and in radians (six entries each),
    saved as LeRobot checkpoints and rolled out closed loop by sim-eval: the same end-effector path
    within SAME_ROLLOUT_M up to the first near-tie the two searches break apart, and the same metrics."""
    from lerobot_xekbc.policy.processor_steps import StateNoiseStep
    from lerobot_xekbc.policy.training import dataset_tensors, train_in_process
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    reports = {}
    for name in ("so101", "so101_in_radians"):
        root, card = datasets[name]
        policy, info = _policy(root)
        states, actions = dataset_tensors(info)
        train_in_process(policy, states, actions, STEPS, BATCH, SEED)
        checkpoint = tmp_path / name / "pretrained_model"
        policy.save_pretrained(checkpoint)
        loaded = PolicyWithProcessors.from_pretrained(checkpoint)
        noise = next(s for s in loaded.pre.steps if isinstance(s, StateNoiseStep)).std
        assert np.allclose(noise, [np.degrees(0.01) if name == "so101" else 0.01] * 5 + [1.0])
        options = SimEvalOptions(robot=str(card), record=False, snapshots=False, progress=False)
        reports[name] = sim_eval(checkpoint, root, tmp_path / name / "sim", options)
    degrees, radians = reports["so101"], reports["so101_in_radians"]
    gaps = np.linalg.norm(degrees.rollout.positions - radians.rollout.positions, axis=1)
    picks = np.abs(degrees.rollout.actions[:, :5] - np.degrees(radians.rollout.actions[:, :5])).max(axis=1)
    tie = int(np.argmax(picks > SAME_ACTION_DEG)) if (picks > SAME_ACTION_DEG).any() else len(picks)
    print(f"the same picks for {tie} of {len(picks)} steps; largest end-effector gap {gaps.max():.2e} m")
    assert gaps[: tie + 1].max() < SAME_ROLLOUT_M  # the same motion up to the first tie broken apart
    np.testing.assert_allclose(
        degrees.rollout.observations[: tie + 1, :5],
        np.degrees(radians.rollout.observations[: tie + 1, :5]),
        atol=1e-2,
    )
    assert gaps.max() < AFTER_A_TIE_M
    for key, tolerance in (
        ("aligned_distance_normalised", 0.02),
        ("ee_rmse_m", 0.002),
        ("joint_rmse", 0.01),
        ("shape_error", 0.03),
    ):
        assert degrees.metrics[key] == pytest.approx(
            radians.metrics[key], abs=tolerance if tie < len(picks) else 1e-4
        ), key


def test_the_lerobot_eval_env_observes_and_acts_in_degrees(datasets) -> None:  # noqa: ANN001
    """``xekbc_pybullet`` on the SO-101 dataset: six features, spaces in degrees and 0..100, and the
    dataset's own actions replayed through ``step`` track the reference."""
    import gymnasium as gym

    from lerobot_xekbc.envs import GYM_ID
    from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig

    root = datasets["so101"][0]
    config = XekbcPyBulletEnvConfig(robot="so101", dataset_root=str(root))
    assert config.features["action"].shape == (6,) and config.features["agent_pos"].shape == (6,)
    env = gym.make(GYM_ID, disable_env_checker=True, **config.gym_kwargs).unwrapped
    try:
        assert env.action_space.high[1] == pytest.approx(100.0) and env.action_space.high[5] == 100.0
        observation, _ = env.reset(seed=0)
        frames = read_frames(read_info(root), ("observation.state", "action"), episodes=[0])
        np.testing.assert_allclose(observation["agent_pos"], frames["observation.state"][0], atol=1e-3)
        rewards = []
        for action in frames["action"]:
            observation, reward, _, _, info = env.step(action)
            rewards.append(reward)
        np.testing.assert_allclose(observation["agent_pos"][:5], frames["action"][-1][:5], atol=1.0)
        assert min(rewards) > 0.8 and info["max_ee_error_m"] < 0.01
    finally:
        env.close()


def test_lerobot_train_saves_the_degree_units_with_the_processors(
    datasets,  # noqa: ANN001
    tmp_path: Path,
) -> None:
    """``lerobot-train`` on the degree dataset: the saved pre-processor perturbs by 0.573 degrees per
    arm entry and 1 for the gripper, and the post-processor clips to the limits in degrees."""
    import json
    import subprocess
    import sys

    from safetensors.torch import load_file

    root = datasets["so101"][0]
    out = tmp_path / "run"
    command = [str(Path(sys.executable).parent / "lerobot-train"), "--policy.type=xekbc_ibc"]
    command += ["--dataset.repo_id=local/xekbc_so101", f"--dataset.root={root}", "--steps=2", "--save_freq=2"]
    command += ["--batch_size=16", "--policy.hidden_dim=16", "--policy.num_layers=1", "--num_workers=0"]
    command += ["--policy.push_to_hub=false", "--policy.device=cpu", f"--output_dir={out}"]
    env = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}
    result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    checkpoint = out / "checkpoints" / "last" / "pretrained_model"
    pre = json.loads((checkpoint / "policy_preprocessor.json").read_text())
    noise = next(s for s in pre["steps"] if s["registry_name"] == "xekbc_state_noise")["config"]["std"]
    assert np.allclose(noise, [np.degrees(0.01)] * 5 + [1.0])
    post = json.loads((checkpoint / "policy_postprocessor.json").read_text())
    target = next(s for s in post["steps"] if s["registry_name"] == "xekbc_joint_target")
    limits = load_file(str(checkpoint / target["state_file"]))
    assert np.allclose(limits["joint_upper"].numpy(), [110.0, 100.0, 96.83, 95.0, 162.79, 100.0], atol=0.01)
