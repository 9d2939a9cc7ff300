"""The PyBullet evaluator and the ``xekbc_pybullet`` env, with real PyBullet, LeRobot and Rerun."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from rrd_tools import column_values, entity_frames

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

LEROBOT_BIN = Path(sys.executable).parent
ENV = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}
SEGMENT_S = ((0.0, 4.0),)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def nao_dataset(tmp_path_factory) -> Path:  # noqa: ANN001
    root = tmp_path_factory.mktemp("sim_nao")
    options = BuildOptions(progress=False, segments=SEGMENT_S)
    return build_datasets([bundled_demo()], ["nao"], root, options).datasets["nao"]


@pytest.fixture(scope="module")
def nao_checkpoint(nao_dataset: Path, tmp_path_factory) -> Path:  # noqa: ANN001
    out = tmp_path_factory.mktemp("sim_train") / "run"
    result = subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            "--policy.type=xekbc_ibc",
            "--dataset.repo_id=local/xekbc_nao",
            f"--dataset.root={nao_dataset}",
            "--steps=3",
            "--save_freq=3",
            "--batch_size=32",
            "--policy.hidden_dim=32",
            "--policy.num_layers=2",
            "--policy.energy=quadratic",
            "--policy.counter_examples.type=model",
            "--policy.push_to_hub=false",
            "--policy.device=cpu",
            "--num_workers=0",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=out.parent,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return out / "checkpoints" / "last" / "pretrained_model"


def test_replaying_the_datasets_actions_tracks_the_reference(nao_dataset: Path, tmp_path: Path) -> None:
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval
    from lerobot_xekbc.sim.metrics import evaluation_steps

    report = sim_eval(
        None, nao_dataset, tmp_path, SimEvalOptions(record=False, snapshots=False, progress=False)
    )
    m = report.metrics
    # The rollout runs half as long again as the episode (the arm then holds its last target).
    assert m["reference_steps"] == 119 and m["steps"] == evaluation_steps(119) == 180
    assert report.rollout.q.shape == (181, 5)
    assert m["follows"] and m["completed"] and 0.95 <= m["pace"] <= 1.0
    # Measured on this demo: joint RMSE 0.0008 rad, EE RMSE 0.2 mm, worst frame 0.7 mm.
    assert m["joint_rmse"] < 0.004
    assert m["ee_rmse_m"] < 0.001 and m["ee_max_error_m"] < 0.003
    assert m["shape_error"] < 0.02 and m["success"]
    assert (
        m["aligned_distance_m"] <= m["ee_rmse_m"] + 1e-9 and m["follows"]
    )  # the frame-by-frame match is one alignment
    assert m["peak_joint_speed_ratio"] <= 1.01
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["ee_rmse_m"] == pytest.approx(m["ee_rmse_m"]) and not list(tmp_path.glob(".*partial*"))


def test_the_simulator_is_deterministic_and_keeps_the_urdf_limits() -> None:
    card = load_card("mh5")
    model = card.model
    runs = []
    for _ in range(2):
        with ArmSimulation(card, SimParams(fps=30, substeps=8, seed=3, initial_noise=0.01)) as sim:
            q = [sim.reset(card.home_q)]
            far = model.upper + 2.0  # beyond every position limit
            q += [sim.step(far) for _ in range(60)]
            runs.append((np.array(q), sim.peak_speed.copy()))
    assert np.array_equal(runs[0][0], runs[1][0])
    q, peak = runs[0]
    assert (q <= model.upper + 1e-3).all() and (q >= model.lower - 1e-3).all()
    assert np.allclose(q[-1], model.upper, atol=0.02)  # the clipped target is reached
    assert (peak > 0.9 * model.velocity_limit).any()
    with ArmSimulation(card, SimParams(fps=30, substeps=8)) as sim:
        sim.reset(card.home_q)
        inside = model.lower + 0.8 * (model.upper - model.lower)
        last = [sim.step(inside) for _ in range(90)][-1]
        assert np.allclose(last, inside, atol=1e-3)
        assert (sim.peak_speed <= model.velocity_limit * 1.01).all()  # motors capped at the URDF velocity


def _lerobot_eval(checkpoint: Path, robot: str, out: Path, *options: str) -> subprocess.CompletedProcess:
    """``lerobot-eval`` of ``checkpoint`` in the ``xekbc_pybullet`` env on ``robot``, one episode."""
    return subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--env.type=xekbc_pybullet",
            f"--env.policy_path={checkpoint}",
            *options,
            f"--env.robot={robot}",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=out.parent,
    )


def test_lerobot_eval_runs_a_checkpoint_in_the_env(nao_checkpoint: Path, tmp_path: Path) -> None:
    out = tmp_path / "eval"
    result = _lerobot_eval(nao_checkpoint, "nao", out, "--env.render_width=64", "--env.render_height=48")
    assert result.returncode == 0, result.stderr[-3000:]
    overall = json.loads((out / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1
    assert 0 < overall["avg_sum_reward"] <= 119 and 0 < overall["avg_max_reward"] <= 1
    assert overall["pc_success"] in (0.0, 100.0)
    assert Path(overall["video_paths"][0]).stat().st_size > 0


def test_a_policy_for_one_robot_is_refused_on_another(nao_checkpoint: Path, tmp_path: Path) -> None:
    result = _lerobot_eval(nao_checkpoint, "amir", tmp_path / "eval")
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert "RobotMismatchError" in last and "'nao'" in last and "'amir'" in last
    assert "RShoulderPitch" in last and load_card("amir").model.joint_names[0] in last

    from lerobot_xekbc.sim.checkpoint import RobotMismatchError, check_policy_robot, read_checkpoint

    info = read_checkpoint(nao_checkpoint)
    check_policy_robot(info, "nao", load_card("nao").model.joint_names)
    with pytest.raises(RobotMismatchError, match="trained for robot 'nao'.*cannot drive robot 'mh5'"):
        check_policy_robot(info, "mh5", load_card("mh5").model.joint_names)


def test_a_policy_is_refused_at_another_frame_rate_than_it_was_trained_at(
    nao_checkpoint: Path, tmp_path: Path
) -> None:
    """A policy steps once per training frame: on a 15 fps reference a 30 fps policy would move at
    half speed (on a 60 fps one, at twice its speed limits); sim-eval and lerobot-eval's env refuse it."""
    from lerobot_xekbc.sim.checkpoint import RateMismatchError
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    options = BuildOptions(progress=False, segments=SEGMENT_S, fps=15)
    slower = build_datasets([bundled_demo()], ["nao"], tmp_path / "ds", options).datasets["nao"]
    quiet = SimEvalOptions(record=False, snapshots=False, progress=False)
    with pytest.raises(RateMismatchError, match=r"runs at 15 fps, the policy .* trained at 30 fps") as error:
        sim_eval(nao_checkpoint, slower, tmp_path / "eval", quiet)
    assert "--target-fps 30" in str(error.value) and str(slower) in str(error.value)
    assert not (tmp_path / "eval").exists()
    result = _lerobot_eval(nao_checkpoint, "nao", tmp_path / "lerobot_eval", f"--env.dataset_root={slower}")
    assert result.returncode != 0
    assert "RateMismatchError" in result.stderr and "runs at 15 fps" in result.stderr


def test_one_checkpoint_gives_one_rollout(nao_checkpoint: Path, nao_dataset: Path, tmp_path: Path) -> None:
    """The energy search samples from torch's generator; the evaluator seeds it for every rollout."""
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    quiet = SimEvalOptions(record=False, snapshots=False, progress=False)
    first = sim_eval(nao_checkpoint, nao_dataset, tmp_path / "first", quiet)
    torch.rand(1000)  # whatever ran in between
    again = sim_eval(nao_checkpoint, nao_dataset, tmp_path / "again", quiet)
    np.testing.assert_array_equal(first.rollout.q, again.rollout.q)
    assert first.metrics["aligned_distance_m"] == again.metrics["aligned_distance_m"]
    other = sim_eval(nao_checkpoint, nao_dataset, tmp_path / "other", replace(quiet, seed=1))
    assert not np.array_equal(first.rollout.targets, other.rollout.targets)  # the seed is what fixes it


def test_sim_eval_writes_metrics_figures_snapshots_and_a_recording(
    nao_checkpoint: Path, nao_dataset: Path, tmp_path: Path, capsys
) -> None:  # noqa: ANN001
    import torch

    from lerobot_xekbc.cli.main import main
    from lerobot_xekbc.ebm.denormals import denormals_flushed
    from lerobot_xekbc.embodiment import EmbodimentModel, robot_energy
    from lerobot_xekbc.sim.metrics import evaluation_steps

    torch.manual_seed(0)
    model_dir = tmp_path / "embodiment"
    EmbodimentModel().save_pretrained(model_dir)  # untrained: checks the plumbing, not the gap
    out = tmp_path / "sim"
    flushed_before = denormals_flushed()
    code = main(
        [
            "sim-eval",
            "--policy",
            str(nao_checkpoint),
            "--dataset",
            str(nao_dataset),
            "--out",
            str(out),
            "--embodiment-model",
            str(model_dir),
        ]
    )
    assert denormals_flushed() == flushed_before  # inference leaves the process's float settings as found
    assert code == 0, capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "ee_rmse_m",
        "ee_rmse_normalised",
        "shape_error",
        "joint_rmse",
        "steps",
        "peak_joint_speed_ratio",
        "time_to_complete_s",
        "energy_mean",
        "aligned_distance_m",
        "aligned_distance_normalised",
    ):
        assert np.isfinite(metrics[key]), key
    assert metrics["reference_steps"] == 119 and metrics["robot"] == "nao"
    # the targets went through the collision guard, and their clearance is reported
    assert metrics["collision_guard"] and metrics["target_self_collision_frames"] == 0
    assert metrics["target_min_clearance_m"] >= metrics["collision_margin_m"] - 1e-12
    assert 0 <= metrics["guard_changed_targets"] <= metrics["steps"]
    assert "targets sent: 0 frames into the floor, 0 into the robot itself" in capsys.readouterr().out
    saved = np.load(out / "rollout.npz")
    assert saved["guarded"].sum() == metrics["guard_changed_targets"]
    expected = robot_energy(
        EmbodimentModel.from_pretrained(str(model_dir)), load_card("nao"), saved["q"], fps=30.0
    )
    assert metrics["energy_mean"] == pytest.approx(float(np.nanmean(expected)), rel=1e-5)
    for name in ("ee_trajectory.png", "snapshots.png", "energy.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    frames = {e.lstrip("/"): v for e, v in entity_frames(out / "sim_eval.rrd").items()}
    links = [e for e in frames if e.startswith("world/robot/")]
    assert "world/robot/r_gripper" in links and any("/visual_" in e for e in links)
    frames_logged = evaluation_steps(119) + 1  # the rollout runs 1.5x the episode's 119 steps
    assert len(frames["world/robot/r_gripper"]) == frames_logged == len(frames["world/robot/chain"])
    assert {
        "world/reference_trail",
        "world/rollout_trail",
        "plots/ee_error_m",
        "plots/energy/rollout",
    } <= set(frames)
    trail = column_values(out / "sim_eval.rrd", "/world/rollout_trail", "LineStrips3D:strips")
    assert np.allclose(np.array(trail[0][0]), saved["positions"], atol=1e-5)
    energy = column_values(out / "sim_eval.rrd", "/plots/energy/rollout", "Scalars:scalars")
    finite = np.isfinite(saved["energy"])
    assert finite.sum() == frames_logged - 2
    assert np.allclose(np.ravel(energy), saved["energy"][finite], rtol=1e-5)


def test_sim_eval_refuses_bad_input_in_one_line(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    from lerobot_xekbc.cli.main import main

    assert (
        main(["sim-eval", "--replay", "--dataset", str(tmp_path / "missing"), "--out", str(tmp_path / "o")])
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing" in err and "info.json" in err


def test_a_builtin_policy_on_the_joint_state_runs_through_the_same_evaluator(tmp_path: Path) -> None:
    """ACT with observation.environment_state = q_t (configs/train/act_demo.json), as in docs/simulation.md."""
    from lerobot_xekbc.resources import configs_dir
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    options = BuildOptions(progress=False, segments=SEGMENT_S, environment_state=True)
    root = build_datasets([bundled_demo()], ["nao"], tmp_path / "data", options).datasets["nao"]
    out = tmp_path / "act"
    result = subprocess.run(
        [
            str(LEROBOT_BIN / "lerobot-train"),
            f"--config_path={configs_dir() / 'train' / 'act_demo.json'}",
            "--dataset.repo_id=local/xekbc_nao",
            f"--dataset.root={root}",
            "--steps=2",
            "--save_freq=2",
            "--batch_size=8",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    checkpoint = out / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == "act"
    report = sim_eval(
        checkpoint, root, tmp_path / "eval", SimEvalOptions(record=False, snapshots=False, progress=False)
    )
    m = report.metrics
    assert (
        m["reference_steps"] == 119 and np.isfinite([m["ee_rmse_m"], m["joint_rmse"], m["shape_error"]]).all()
    )
    limits = load_card("nao").model
    assert (report.rollout.targets >= limits.lower - 1e-6).all() and (
        report.rollout.targets <= limits.upper + 1e-6
    ).all()


def test_a_robot_card_given_by_path_goes_through_datasets_and_the_simulator(tmp_path: Path) -> None:
    """Any URDF arm: example-robot-data's Panda, described only by a card file outside the package."""
    from lerobot_xekbc.resources import example_robot_data_dir
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    card = tmp_path / "lab_panda.toml"  # a name no bundled card has
    urdf = example_robot_data_dir() / "panda_description" / "urdf" / "panda.urdf"
    card.write_text(
        f'name = "lab_panda"\nurdf = "{urdf}"\nbase_link = "panda_link0"\ntip_link = "panda_hand_tcp"\n'
        "home = [0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]\n"
    )
    options = BuildOptions(progress=False, segments=((0.0, 2.0),))
    root = build_datasets([bundled_demo()], [str(card)], tmp_path / "data", options).datasets["lab_panda"]
    assert json.loads((root / "meta" / "xekbc.json").read_text())["robot"]["name"] == "lab_panda"
    quiet = SimEvalOptions(record=False, snapshots=False, progress=False)
    with pytest.raises(Exception, match="not a bundled robot card; pass --robot"):
        sim_eval(None, root, tmp_path / "refused", quiet)
    report = sim_eval(
        None,
        root,
        tmp_path / "replay",
        SimEvalOptions(robot=str(card), record=False, snapshots=False, progress=False),
    )
    m = report.metrics
    assert m["robot"] == "lab_panda" and m["reference_steps"] == 59 and report.rollout.q.shape == (91, 7)
    assert np.isfinite([m["ee_rmse_m"], m["joint_rmse"], m["reference_peak_joint_speed_ratio"]]).all()


def test_path_distance_ignores_phase_where_ee_rmse_counts_it() -> None:
    from lerobot_xekbc.retarget.metrics import path_rmse
    from lerobot_xekbc.sim.metrics import path_distance

    phase = np.linspace(0, 4 * np.pi, 300)
    circle = np.stack((0.1 * np.cos(phase), 0.1 * np.sin(phase), np.zeros_like(phase)), axis=1)
    behind = np.stack((0.1 * np.cos(phase - 1.0), 0.1 * np.sin(phase - 1.0), np.zeros_like(phase)), axis=1)
    assert path_rmse(behind, circle) > 0.09  # a radian behind: about one radius off at every frame
    assert path_distance(behind, circle) < 0.002
    smaller = 0.5 * circle
    assert abs(path_distance(smaller, circle) - 0.05) < 0.002
    still = np.repeat(circle[:1], 300, axis=0)  # standing on the path is not tracing it
    assert path_distance(still, circle) > 0.05


def test_aligned_distance_lets_the_pace_vary_but_not_the_order() -> None:
    from lerobot_xekbc.retarget.metrics import path_rmse
    from lerobot_xekbc.sim.metrics import aligned_distance, path_distance, path_size

    phase = np.linspace(0, 4 * np.pi, 300)

    def circle(angle: np.ndarray) -> np.ndarray:
        return np.stack((0.1 * np.cos(angle), 0.1 * np.sin(angle), np.zeros_like(angle)), axis=1)

    reference = circle(phase)
    size = path_size(reference)
    assert aligned_distance(reference, reference) == 0.0
    slower = circle(0.8 * phase)  # the same circle at 80 % of the pace: four fifths of the way round
    assert path_rmse(slower, reference) > 0.5 * size
    assert aligned_distance(slower, reference) < 0.25 * size
    back = np.concatenate((reference[:150], reference[149::-1]))  # halfway, then back the same way
    assert path_distance(back, reference) < 0.01 * size  # every point is on the path...
    assert aligned_distance(back, reference) > 0.5 * size  # ...but not in the reference's order
    still = np.repeat(reference[:1], 300, axis=0)
    assert aligned_distance(still, reference) > size
    long_phase = np.linspace(
        0, 4 * np.pi, 3000
    )  # a long capture is subsampled, not refused or swapped to disk
    long_distance = aligned_distance(circle(0.8 * long_phase), circle(long_phase))
    assert abs(long_distance - aligned_distance(slower, reference)) < 0.05 * size


def test_following_asks_for_the_path_in_order_and_at_the_demonstrations_pace() -> None:
    from lerobot_xekbc.sim.metrics import PACE_FACTOR, completion, evaluation_steps, follows, path_size

    def circle(turns: float, frames: int) -> np.ndarray:
        angle = np.linspace(0, 2 * np.pi * turns, frames)
        return np.stack((0.1 * np.cos(angle), 0.1 * np.sin(angle), np.zeros_like(angle)), axis=1)

    reference = circle(2, 300)  # twice round, 299 steps
    size, frames = path_size(reference), evaluation_steps(299) + 1
    for pace in (0.5, 0.8, 1.0, 1.25, 1.6):  # the same circle, completed at pace x the episode's duration
        turns = 2 * (frames - 1) / (299 * pace)
        rollout = circle(turns, frames)  # and going on round after completing it
        done = completion(rollout, reference)
        measured = done.end_frame / 299
        assert done.distance_m < 0.05 * size
        if pace <= PACE_FACTOR:
            assert abs(measured - pace) < 0.02, (pace, measured)
        else:  # not completed by the end of the rollout: its last frame, past the factor
            assert done.end_frame == frames - 1 and measured > PACE_FACTOR
        assert follows(done.distance_m / size, measured) == (1 / PACE_FACTOR <= pace <= PACE_FACTOR)
    held = np.concatenate((reference, np.repeat(reference[-1:], frames - 300, axis=0)))
    assert completion(held, reference).end_frame == 299  # holding still after the end adds nothing
    still = np.repeat(reference[:1], frames, axis=0)
    done = completion(still, reference)
    assert not follows(done.distance_m / size, done.end_frame / 299)


def test_the_env_succeeds_when_the_rollout_follows(nao_dataset: Path) -> None:
    """``xekbc_pybullet``'s success is sim-eval's ``follows``: the episode's own actions (then held)
    follow; holding the first pose does not, nor does the same path played at twice the duration."""
    import gymnasium as gym

    from lerobot_xekbc.datasets import read_frames, read_info
    from lerobot_xekbc.envs import GYM_ID
    from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig
    from lerobot_xekbc.sim.metrics import evaluation_steps

    config = XekbcPyBulletEnvConfig(robot="nao", dataset_root=str(nao_dataset))
    actions = read_frames(read_info(nao_dataset), ("action",), episodes=[0])["action"]
    slow = np.repeat(actions, 2, axis=0)
    env = gym.make(GYM_ID, disable_env_checker=True, **config.gym_kwargs).unwrapped
    try:
        for name, commands, expected in (
            ("replay", actions, True),
            ("hold", actions[:1], False),
            ("slow", slow, False),
        ):
            observation, _ = env.reset(seed=0)
            first = observation["agent_pos"]
            steps = 0
            truncated = False
            while not truncated:
                command = commands[min(steps, len(commands) - 1)] if name != "hold" else first
                _, _, _, truncated, info = env.step(command)
                steps += 1
            assert steps == evaluation_steps(len(actions)), name
            assert info["is_success"] is expected, (name, info)
        assert info["pace"] > 1.5  # the slow one had not completed by the episode's end
    finally:
        env.close()


def test_target_speed_counts_the_commanded_motion_and_target_step_the_lag_behind_it() -> None:
    """Targets 0.1 rad apart at 30 fps move at 3 rad/s, 1.5x a 2 rad/s limit; an arm that lags one
    target behind a motion within the limit has a step ratio above 1 and a speed ratio within it."""
    from lerobot_xekbc.sim.metrics import peak_target_ratios
    from lerobot_xekbc.sim.rollout import Rollout

    def rollout(q: np.ndarray, targets: np.ndarray) -> Rollout:
        return Rollout(q, targets, np.zeros((len(q), 3)), np.zeros(1), 30.0, "test")

    ramp = 0.1 * np.arange(11.0)[:, None]
    speed, step = peak_target_ratios(rollout(ramp, ramp[1:]), np.array([2.0]))
    assert speed == pytest.approx(1.5) and step == pytest.approx(1.5)
    slow = 0.05 * np.arange(12.0)[:, None]  # 1.5 rad/s; the arm a frame behind the last target
    lagging = np.vstack((slow[:1], slow[:-1]))
    speed, step = peak_target_ratios(rollout(lagging, slow[1:]), np.array([2.0]))
    assert speed == pytest.approx(0.75) and step == pytest.approx(1.5)
    assert peak_target_ratios(rollout(ramp[:1], ramp[:0]), np.array([2.0])) == (0.0, 0.0)
