"""The human embodiment model and the embodiment-gap evaluation (paper §3.4.2, §4.2)."""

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

from lerobot_xekbc.demonstration import load_demonstration, prepare
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.ebm.denormals import denormals_flushed
from lerobot_xekbc.embodiment import (
    EmbodimentConfig,
    EmbodimentModel,
    human_features,
    motion_energy,
    robot_energy,
    robot_features,
    state_action,
    train_embodiment_model,
)
from lerobot_xekbc.embodiment.calibration import HUMAN_LIKE_PERCENTILE, HumanCalibration, HumanSplit
from lerobot_xekbc.embodiment.model import ablate
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics import RobotCard, load_card
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import retarget

SMALL = EmbodimentConfig(hidden_dim=128, num_layers=3, epochs=80, seed=3)


@pytest.fixture(scope="module")
def demo():  # noqa: ANN201
    return load_demonstration(bundled_demo())


@pytest.fixture(scope="module")
def human(demo):  # noqa: ANN001, ANN201
    return human_features(demo.motion, SMALL.max_units, demo.sequence.fps)


@pytest.fixture(scope="module")
def trained(human):  # noqa: ANN001, ANN201
    """The small model trained, as the gap trains it, on the demo's frames outside the held-out blocks."""
    return train_embodiment_model(HumanSplit().parts(human)[0], SMALL, progress=False)


def _mean(model: EmbodimentModel, motion) -> float:  # noqa: ANN001
    return float(np.nanmean(motion_energy(model, motion)))


def test_the_layout_pads_each_embodiment_own_jam(human, demo) -> None:  # noqa: ANN001
    assert human.Q.shape == (demo.motion.q.shape[0], 4, 3)
    np.testing.assert_array_equal(human.occupied[:2], [[True, True, True], [True, False, True]])
    assert not human.occupied[2:].any() and not human.Q[:, 2:].any()
    states, actions = state_action(human)
    assert states.shape == (human.num_frames - 2, 24) and actions.shape == (human.num_frames - 2, 3 + 6 + 12)
    lbr = robot_features(load_card("lbr"), np.zeros((5, 7)), 4, 30.0)
    assert lbr.occupied.sum() == 7
    with pytest.raises(XekbcError, match="lbr has 4 joint units.*--max-units 4"):
        robot_features(load_card("lbr"), np.zeros((5, 7)), 3, 30.0)
    with pytest.raises(XekbcError, match=r"nao: expected a \(frames, 5\)"):
        robot_features(load_card("nao"), np.zeros((5, 7)), 4, 30.0)


def test_the_human_gets_lower_energy_than_its_frames_shuffled_or_mismatched(trained, human) -> None:  # noqa: ANN001
    model, log = trained
    assert log.losses[-1] < 0.75 * log.losses[0]
    own = _mean(model, human)
    order = np.random.default_rng(0).permutation(human.num_frames)
    shuffled = replace(
        human, Q=human.Q[order], positions=human.positions[order], rotations=human.rotations[order]
    )
    shift = human.num_frames // 3  # a third of the demo: the pose of another point on the circle
    mismatched = replace(
        human, positions=np.roll(human.positions, shift, 0), rotations=np.roll(human.rotations, shift, 0)
    )
    assert own < _mean(model, shuffled) - 5.0
    assert own < _mean(model, mismatched) - 1.0
    # Frame by frame too, not only on average.
    assert (motion_energy(model, human) < motion_energy(model, mismatched))[1:-1].mean() > 0.7


def test_a_robot_identical_to_the_human_gets_the_human_energy(trained, human, demo) -> None:  # noqa: ANN001
    model, _ = trained
    twin = RobotCard(
        "human_twin", Path("human_arm_5dof.urdf"), "torso", "wrist", kind="human", human_spec=demo.motion.spec
    )
    as_robot = robot_features(twin, demo.motion.q, SMALL.max_units, demo.sequence.fps)
    np.testing.assert_allclose(as_robot.Q, human.Q, atol=1e-12)
    np.testing.assert_allclose(as_robot.positions, human.positions, atol=1e-9)
    np.testing.assert_allclose(as_robot.rotations, human.rotations, atol=1e-9)
    np.testing.assert_allclose(
        robot_energy(model, twin, demo.motion.q, demo.sequence.fps), motion_energy(model, human), atol=1e-4
    )
    # Through the retargeting too: the twin's JAM transfer is the human's motion.
    short = prepare(synthesize_demo("circle", frames=40, laps=0.5, seed=2).sequence)
    result = retarget(short, replace(twin, human_spec=short.motion.spec))
    np.testing.assert_allclose(
        robot_energy(model, replace(twin, human_spec=short.motion.spec), result.jam.q),
        motion_energy(model, human_features(short.motion, 4, 30.0)),
        atol=1e-4,
    )


def test_training_is_deterministic_given_the_seed(human) -> None:  # noqa: ANN001
    config = replace(SMALL, epochs=3, hidden_dim=32, num_layers=2)
    first, _ = train_embodiment_model([human], config, progress=False)
    again, _ = train_embodiment_model([human], config, progress=False)
    other, _ = train_embodiment_model([human], replace(config, seed=4), progress=False)
    e1, e2, e3 = (motion_energy(m, human) for m in (first, again, other))
    np.testing.assert_array_equal(e1, e2)
    assert np.nanmax(np.abs(e1 - e3)) > 1e-3
    assert not denormals_flushed()  # training flushed subnormals only while it ran


def test_the_model_saves_and_loads_like_a_hub_model(trained, human, tmp_path: Path) -> None:  # noqa: ANN001
    model, _ = trained
    model.save_pretrained(tmp_path / "model")
    assert {"config.json", "model.safetensors"} <= {p.name for p in (tmp_path / "model").iterdir()}
    loaded = EmbodimentModel.from_pretrained(str(tmp_path / "model"))
    assert loaded.config == model.config
    np.testing.assert_array_equal(motion_energy(loaded, human), motion_energy(model, human))


def test_ablations_remove_exactly_their_inputs() -> None:
    states, actions = torch.randn(4, 24), torch.randn(4, 21)
    s, a = ablate(states, actions, "no_joint_angles", 12)
    assert not s[:, :12].any() and torch.equal(s[:, 12:], states[:, 12:]) and torch.equal(a, actions)
    s, a = ablate(states, actions, "no_ee_pose", 12)
    assert torch.equal(s, states) and not a[:, :9].any() and torch.equal(a[:, 9:], actions[:, 9:])
    s, a = ablate(states, actions, "no_joint_velocities", 12)
    assert torch.equal(s[:, :12], states[:, :12]) and not s[:, 12:].any() and not a[:, 9:].any()
    assert torch.equal(a[:, :9], actions[:, :9])
    with pytest.raises(ValueError, match="unknown ablation"):
        ablate(states, actions, "no_time", 12)


def test_xekbc_gap_writes_report_figures_recording_and_reloads_its_model(tmp_path: Path) -> None:
    demo_dir = tmp_path / "demo"
    subprocess.run(
        [sys.executable, "-m", "lerobot_xekbc.cli.main", "make-demo", str(demo_dir), "--frames", "60"],
        check=True,
        capture_output=True,
    )
    from lerobot_xekbc.resources import example_robot_data_dir

    panda = tmp_path / "panda.toml"  # a robot described only by a card outside the package
    panda.write_text(
        f'name = "panda"\nurdf = "{example_robot_data_dir() / "panda_description/urdf/panda.urdf"}"\n'
        'base_link = "panda_link0"\ntip_link = "panda_hand_tcp"\nhome = [0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]\n'
    )
    out = tmp_path / "gap"
    command = [
        sys.executable,
        "-m",
        "lerobot_xekbc.cli.main",
        "gap",
        str(demo_dir),
        "--robot",
        "nao",
        "--robot",
        str(panda),
        "--robot",
        "mh5",
        "--out",
        str(out),
        "--epochs",
        "5",
        "--hidden-dim",
        "32",
        "--layers",
        "2",
    ]
    run = subprocess.run(
        command, capture_output=True, text=True, env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "Ranking" in run.stdout and "| nao | imk |" in run.stdout
    report = json.loads((out / "report.json").read_text())
    assert set(report["embodiments"]) == {"human", "nao", "panda", "mh5"}
    assert set(report["embodiments"]["nao"]) == {"ik", "jam", "imk"}
    entry = report["embodiments"]["mh5"]["imk"]
    assert set(entry) == {"full", "no_joint_angles", "no_ee_pose", "no_joint_velocities"}
    demo_frames = next(iter(entry["full"]["per_frame"].values()))
    per_frame = demo_frames["energy"]  # frames 1 .. 58
    # means count the held-out frames only: the model trained on the human frames the others copy
    held_out = np.flatnonzero(HumanSplit().scored(60, 30.0))
    assert demo_frames["counted"] == held_out.tolist()
    assert len(per_frame) == 58
    assert entry["full"]["mean"] == pytest.approx(np.mean(np.asarray(per_frame)[held_out - 1]))
    assert entry["full"]["gap_to_human"] == pytest.approx(entry["full"]["mean"] - report["human_energy_mean"])
    for robot, chosen in report["selection"].items():
        means = {m: report["embodiments"][robot][m]["full"]["mean"] for m in ("ik", "jam", "imk")}
        assert chosen["method"] == min(means, key=means.get)
    assert sorted(report["ranking"]["imk"]) == ["mh5", "nao", "panda"]
    for name in (
        "energy_full",
        "energy_no_joint_angles",
        "energy_no_ee_pose",
        "energy_no_joint_velocities",
        "energy_candidates",
    ):
        assert (out / f"{name}.png").stat().st_size > 10_000
    frames = entity_frames(out / "embodiment_gap.rrd")
    assert len(frames["/plots/energy/full/mh5/imk"]) == 58
    assert len(frames["/plots/energy/no_ee_pose/human/human"]) == 58
    human_entry = report["embodiments"]["human"]["human"]["full"]
    assert 0 <= human_entry["human_percentile"] <= 100 and "human percentile" in run.stdout
    assert any(e.startswith("/world/robots/nao/arm") for e in frames)
    assert any(e.startswith("/world/robots/panda/arm") for e in frames)
    energies = column_values(out / "embodiment_gap.rrd", "/plots/energy/full/mh5/imk", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(energies), per_frame, rtol=1e-5)

    again = subprocess.run(
        [
            *command[:-6],
            "--out",
            str(tmp_path / "again"),
            "--embodiment-model",
            str(out / "embodiment_model"),
            "--no-rrd",
        ],
        capture_output=True,
        text=True,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"},
    )
    assert again.returncode == 0, again.stderr[-3000:]
    reloaded = json.loads((tmp_path / "again" / "report.json").read_text())
    assert reloaded["embodiments"]["mh5"]["imk"]["full"]["mean"] == pytest.approx(
        entry["full"]["mean"], rel=1e-6
    )


def test_a_dataset_episode_scores_like_the_motion_it_was_built_from(trained, demo, tmp_path: Path) -> None:  # noqa: ANN001
    from dataset_builders import BuildOptions, build_datasets
    from lerobot_xekbc.embodiment.run import dataset_trajectories

    model, _ = trained
    root = build_datasets([bundled_demo()], ["amir"], tmp_path, BuildOptions(progress=False)).datasets["amir"]
    robot, fps, episodes = dataset_trajectories(root)
    assert robot == "amir" and fps == pytest.approx(30.0) and len(episodes) == 1
    q = episodes[0][1]
    result = retarget(demo, "amir")
    np.testing.assert_allclose(q, result.imk.q[:-1], atol=1e-6)  # float32 in the dataset
    np.testing.assert_allclose(
        robot_energy(model, load_card("amir"), q)[1:-1],
        robot_energy(model, load_card("amir"), result.imk.q)[1:-2],
        atol=1e-3,
    )
    with pytest.raises(XekbcError, match="not a LeRobotDataset"):
        dataset_trajectories(tmp_path)


def test_an_so101_dataset_is_read_as_its_joint_angles_not_its_degrees(demo, tmp_path: Path) -> None:  # noqa: ANN001
    """The gap scores a LeRobot-native dataset (degrees, gripper) in the chain's radians."""
    from dataset_builders import BuildOptions, build_datasets
    from lerobot_xekbc.embodiment.run import dataset_trajectories

    root = build_datasets([bundled_demo()], ["so101"], tmp_path, BuildOptions(progress=False)).datasets[
        "so101"
    ]
    robot, _, episodes = dataset_trajectories(root)
    q = episodes[0][1]
    assert robot == "so101" and q.shape[1] == load_card("so101").model.dof
    np.testing.assert_allclose(q, retarget(demo, "so101").imk.q[:-1], atol=1e-5)


def test_xekbc_gap_retargets_with_the_options_the_datasets_take() -> None:
    """`xekbc gap` takes build-dataset's IMK options, so its IMK rows score the motions a dataset built
    with them holds."""
    from lerobot_xekbc.cli.main import build_parser
    from lerobot_xekbc.cli.retarget_cmd import retarget_params

    for command in ("gap", "build-dataset"):
        args = build_parser().parse_args(
            [command, "demo", "--robot", "nao", "--out", "x", "--imk", "joint_weight=0.04", "--retime"]
        )
        params = retarget_params(args)
        assert params.trajectory.joint_weight == 0.04 and params.retime and params.solver == "trajectory"
    paper = retarget_params(
        build_parser().parse_args(["gap", "d", "--robot", "nao", "--out", "x", "--imk-solver", "paper"])
    )
    assert paper.solver == "paper"


def test_frames_that_do_not_move_are_reported_and_left_out_of_the_means(trained, human) -> None:  # noqa: ANN001
    """A capture that freezes at its end (the last pose repeated 40 times) scores like the same
    capture without the frozen frames, and the frozen run is counted; a short pause is not frozen."""
    from lerobot_xekbc.embodiment.evaluate import GapEvaluation, still_frames

    model, _ = trained
    frozen = replace(
        human,
        Q=np.concatenate((human.Q, np.repeat(human.Q[-1:], 40, axis=0))),
        positions=np.concatenate((human.positions, np.repeat(human.positions[-1:], 40, axis=0))),
        rotations=np.concatenate((human.rotations, np.repeat(human.rotations[-1:], 40, axis=0))),
    )
    still = still_frames(frozen)
    assert still[-41:].all() and not still[: human.num_frames - 1].any()
    paused = replace(
        frozen, Q=frozen.Q[: human.num_frames + 2], positions=frozen.positions[: human.num_frames + 2]
    )
    assert not still_frames(paused).any()  # three equal frames are a pause, not a freeze
    evaluation = GapEvaluation()
    evaluation.add(model, human, "human", "human", "clean")
    evaluation.add(model, frozen, "human", "frozen", "frozen")
    assert evaluation.still_count("human", "frozen") == 41 and evaluation.still_count("human", "human") == 0
    clean, kept = evaluation.mean("human", "human"), evaluation.mean("human", "frozen")
    frozen_all = float(np.nanmean(evaluation.select("human", "frozen")[0].energy["full"]))
    assert abs(kept - clean) < 0.05 * abs(clean) + 0.05  # the frozen frames no longer move the mean
    assert abs(frozen_all - clean) > abs(kept - clean)


def test_the_held_out_blocks_never_reach_training() -> None:
    split = HumanSplit(block_seconds=1.0, every=5)
    held = split.held_out(300, 30.0)
    assert held.sum() == 60 and held[120:150].all() and held[270:].all() and not held[:120].any()
    scored = split.scored(300, 30.0)
    assert scored[121:149].all() and not scored[120] and not scored[149] and not (scored & ~held).any()
    assert split.held_out(60, 30.0).tolist() == [False] * 30 + [True] * 30  # short: the last block


def test_the_calibrated_score_tells_held_out_human_motion_from_shuffled_or_mismatched(trained, human) -> None:  # noqa: ANN001
    """Held-out human frames score as human-like; the same frames shuffled in time, or with the
    pose of another moment paired with the joint angles, do not."""
    model, _ = trained
    split = HumanSplit()
    _, held_out = split.parts(human)
    training = split.parts(human)[0]
    # calibrate on half of the held-out blocks, score the other half
    calibration = HumanCalibration.from_energies(
        np.concatenate([motion_energy(model, m) for m in held_out[::2]])
    )
    unseen = held_out[1::2]
    assert unseen, "the demo has at least two held-out blocks"
    genuine = np.concatenate([motion_energy(model, m) for m in unseen])
    assert calibration.percentile(genuine) <= HUMAN_LIKE_PERCENTILE
    rng = np.random.default_rng(0)
    block = training[0]
    order = rng.permutation(block.num_frames)
    shuffled = replace(
        block, Q=block.Q[order], positions=block.positions[order], rotations=block.rotations[order]
    )
    assert not calibration.human_like(motion_energy(model, shuffled))
    shift = block.num_frames // 2
    mismatched = replace(
        block,
        positions=np.roll(block.positions, shift, axis=0),
        rotations=np.roll(block.rotations, shift, axis=0),
    )
    assert not calibration.human_like(motion_energy(model, mismatched))
    assert calibration.percentile(motion_energy(model, block)) < calibration.percentile(
        motion_energy(model, mismatched)
    )
