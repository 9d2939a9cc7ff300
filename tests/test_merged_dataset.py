"""One LeRobotDataset for several robots (build-dataset --merge), read and trained on with LeRobot's own code."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from huggingface_hub import DatasetCard

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.cli.build_dataset_cmd import (
    DATASET_SMOOTHING,
    DATASET_VELOCITY_FRAMES,
    dataset_retarget_params,
)
from lerobot_xekbc.cli.main import main
from lerobot_xekbc.datasets import read_frames, read_info
from lerobot_xekbc.datasets.reader import EMBODIMENT, ROBOT_ID, DatasetError, merged_robots
from lerobot_xekbc.demonstration import DemonstrationOptions, load_demonstration
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.resources import bundled_demo, configs_dir
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.skeleton import write_trc

ROBOTS = ["nao", "amir", "lbr"]
REPO_ID = "local/xekbc_merged_nao_amir_lbr"
ENV = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}

# build-dataset's own defaults: the cut-off chosen from the capture, the velocity over 0.4 s, the
# references' speed headroom.
COMMAND_DEFAULTS = {
    "demo_options": DemonstrationOptions(smoothing_hz=DATASET_SMOOTHING),
    "velocity_frames": DATASET_VELOCITY_FRAMES,
    "params": dataset_retarget_params(),
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):  # noqa: ANN001, ANN201
    """The merged dataset (through the command) and each robot's own dataset of the same demo."""
    root = tmp_path_factory.mktemp("merged")
    robots = [arg for robot in ROBOTS for arg in ("--robot", robot)]
    command = ["build-dataset", str(bundled_demo()), *robots, "--merge", "--environment-state"]
    assert main([*command, "--out", str(root / "merged")]) == 0
    single = build_datasets(
        [bundled_demo()],
        ROBOTS,
        root / "single",
        BuildOptions(progress=False, environment_state=True, **COMMAND_DEFAULTS),
    )
    return root / "merged" / REPO_ID, single


def _column(dataset, key: str) -> np.ndarray:  # noqa: ANN001
    return np.stack(dataset.hf_dataset.with_format("numpy")[key])


def test_merged_dataset_loads_with_lerobot_and_maps_back_to_each_robot(built) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, single = built
    dataset = LeRobotDataset(REPO_ID, root=root)
    assert dataset.num_episodes == len(ROBOTS) and dataset.meta.info["codebase_version"] == "v3.0"
    size = dataset.meta.features["observation.state"]["shape"][0]
    assert size == 3 * max(load_card(r).K.units for r in ROBOTS) == 12
    info = read_info(root)
    robots = merged_robots(info)
    assert list(robots) == ROBOTS and info.robot is None
    episode_index = _column(dataset, "episode_index")
    robot_id = _column(dataset, ROBOT_ID).reshape(-1)
    state, action = _column(dataset, "observation.state"), _column(dataset, "action")
    embodiment = _column(dataset, EMBODIMENT)
    for name, robot in robots.items():
        card = load_card(name)
        assert robot.joint_names == card.K.joint_names and len(robot.indices) == card.K.dof
        assert robot.mask.sum() == card.K.dof and len(set(robot.indices)) == card.K.dof
        own = LeRobotDataset(single.repo_ids[name], root=single.datasets[name])
        rows = np.isin(episode_index, robot.episodes)
        assert rows.sum() == own.num_frames and set(robot_id[rows]) == {robot.index}
        assert np.all(embodiment[rows, : len(ROBOTS)] == np.eye(len(ROBOTS))[robot.index])
        np.testing.assert_array_equal(
            embodiment[rows], np.broadcast_to(robot.embodiment, embodiment[rows].shape)
        )
        for key, merged in (("observation.state", state), ("action", action)):
            np.testing.assert_array_equal(robot.joints(merged[rows]), _column(own, key))
            np.testing.assert_array_equal(robot.shared(_column(own, key)), merged[rows])  # and back
            assert np.all(merged[rows][:, ~robot.mask] == 0)
            for stat in ("mean", "std", "min", "max"):
                np.testing.assert_allclose(
                    robot.stats[key][stat], own.meta.stats[key][stat], rtol=1e-6, atol=1e-7
                )
        # every episode's frame has the same feature shapes as every other robot's
        frame = dataset[int(np.flatnonzero(rows)[0])]
        assert frame["observation.state"].shape == (size,) and frame[EMBODIMENT].shape == (
            len(embodiment[0]),
        )
    pooled = dataset.meta.stats["observation.state"]["mean"]
    np.testing.assert_allclose(pooled, state.mean(axis=0), rtol=1e-5, atol=1e-6)


def test_the_card_says_cross_embodiment_and_lists_the_robots(built) -> None:  # noqa: ANN001
    root, _ = built
    card = DatasetCard.load(root / "README.md")
    assert {"cross-embodiment", *ROBOTS} <= set(card.data.to_dict()["tags"])
    assert "cross-embodiment dataset" in card.text
    for name in ROBOTS:
        assert f"| `{name}` |" in card.text
    meta = json.loads((root / "meta" / "xekbc.json").read_text())
    assert meta["cross_embodiment"]["reference_robot"] == "lbr"
    assert meta["cross_embodiment"]["episode_robots"] == ROBOTS


def _train(policy: list[str], root: Path, out: Path, repo_id: str = REPO_ID) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-train"),
            *policy,
            f"--dataset.repo_id={repo_id}",
            f"--dataset.root={root}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--steps=2",
            "--save_freq=2",
            "--batch_size=4",
            "--num_workers=0",
            f"--output_dir={out}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
    )


@pytest.fixture(scope="module")
def act_checkpoint(built, tmp_path_factory) -> Path:  # noqa: ANN001
    """LeRobot's ACT trained two steps on the merged dataset by lerobot-train."""
    root, _ = built
    out = tmp_path_factory.mktemp("act") / "run"
    act = [
        "--policy.type=act",
        "--policy.chunk_size=5",
        "--policy.n_action_steps=5",
        "--policy.dim_model=32",
        "--policy.n_heads=2",
        "--policy.dim_feedforward=64",
        "--policy.n_encoder_layers=1",
        "--policy.n_decoder_layers=1",
        "--policy.latent_dim=4",
    ]
    result = _train(act, root, out)
    assert result.returncode == 0, result.stderr[-3000:]
    return out / "checkpoints" / "000002" / "pretrained_model"


def test_lerobot_trains_act_on_the_merged_dataset(act_checkpoint: Path) -> None:
    assert (act_checkpoint / "model.safetensors").is_file()


def test_one_policy_of_the_merged_dataset_drives_each_of_its_robots_in_simulation(
    built,  # noqa: ANN001
    act_checkpoint: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """sim-eval on a robot's own dataset: its joints go into the shared vector and its entries of
    the shared action come back as its targets."""
    from lerobot_xekbc.sim.controllers import PolicyController
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    _, single = built
    fed: list[np.ndarray] = []  # the observation.state the policy's pre-processor received
    check = PolicyController.check_robot

    def spy(self, card) -> None:  # noqa: ANN001
        check(self, card)
        pre = self.pre
        self.pre = lambda observation: (
            fed.append(observation["observation.state"].numpy()[0]) or pre(observation)
        )

    monkeypatch.setattr(PolicyController, "check_robot", spy)
    options = SimEvalOptions(record=False, snapshots=False, progress=False)
    robots = merged_robots(read_info(built[0]))
    for name in ("nao", "lbr"):
        fed.clear()
        report = sim_eval(act_checkpoint, single.datasets[name], tmp_path / name, options)
        robot = robots[name]
        assert report.rollout.q.shape[1] == len(robot.indices)
        assert np.isfinite(report.metrics["aligned_distance_m"])
        shared = np.stack(fed)
        assert shared.shape == (len(report.rollout.observations) - 1, len(robot.mask))
        np.testing.assert_allclose(robot.joints(shared), report.rollout.observations[:-1], atol=1e-6)
        assert np.all(shared[:, ~robot.mask] == 0)
    with pytest.raises(XekbcError, match=r"trained on the robots nao, amir, lbr .*cannot drive robot 'mh5'"):
        mh5 = build_datasets([bundled_demo()], ["mh5"], tmp_path / "mh5", BuildOptions(progress=False))
        sim_eval(act_checkpoint, mh5.datasets["mh5"], tmp_path / "mh5_eval", options)
    with pytest.raises(XekbcError, match="pass --dataset ROOT of the robot it should drive"):
        sim_eval(act_checkpoint, None, tmp_path / "none", options)


@pytest.fixture(scope="module")
def ibc_checkpoint(built, tmp_path_factory) -> Path:  # noqa: ANN001
    """xekbc_ibc trained two steps on the merged dataset by lerobot-train with the merged schedule's
    config (configs/train/xekbc_ibc_merged.json, as users run it: the quadratic energy, its exact
    minimum at inference)."""
    root, _ = built
    out = tmp_path_factory.mktemp("ibc") / "run"
    config = f"--config_path={configs_dir() / 'train' / 'xekbc_ibc_merged.json'}"
    result = _train([config], root, out)
    assert result.returncode == 0, result.stderr[-3000:]
    return out / "checkpoints" / "000002" / "pretrained_model"


def test_lerobot_trains_xekbc_ibc_on_the_merged_dataset_with_the_body_beside_the_state(
    built,  # noqa: ANN001
    ibc_checkpoint: Path,
    tmp_path: Path,
) -> None:
    """The energy takes the shared state, its velocity and observation.embodiment; the checkpoint
    drives a robot of the set, and neither sim-eval nor the env take the merged dataset as a reference."""
    from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    root, single = built
    checkpoint = ibc_checkpoint
    config = json.loads((checkpoint / "config.json").read_text())
    size, body = (config["input_features"][key]["shape"][0] for key in ("observation.state", EMBODIMENT))
    assert body == len(merged_robots(read_info(root))["nao"].embodiment)
    from safetensors import safe_open

    with safe_open(checkpoint / "model.safetensors", framework="pt") as weights:
        first = weights.get_tensor("energy.centre.0.weight")
    assert first.shape[1] == 2 * size + body  # mu of (q, velocity, body)
    assert config["energy"] == "quadratic" and config["inference"] == "minimum"
    options = SimEvalOptions(record=False, snapshots=False, progress=False)
    report = sim_eval(checkpoint, single.datasets["amir"], tmp_path / "amir", options)
    assert report.rollout.q.shape[1] == load_card("amir").K.dof
    with pytest.raises(XekbcError, match="needs one robot's own dataset"):
        sim_eval(checkpoint, root, tmp_path / "merged", options)
    with pytest.raises(XekbcError, match="pass --env.dataset_root=ROOT, a dataset of robot 'nao' alone"):
        XekbcPyBulletEnvConfig(robot="nao", policy_path=str(checkpoint)).check_policy()
    with pytest.raises(XekbcError, match="cannot drive robot 'mh5'"):
        XekbcPyBulletEnvConfig(robot="mh5", policy_path=str(checkpoint)).check_policy()


def test_lerobot_eval_drives_a_robot_of_the_set_through_the_env_processors(
    built,  # noqa: ANN001
    ibc_checkpoint: Path,
    tmp_path: Path,
) -> None:
    """The env processors put the robot's joints into the shared vector with its body and take its
    entries of the shared action back; lerobot-eval runs the merged policy on the robot's own env."""
    import torch
    from lerobot.utils.constants import OBS_STATE

    from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig

    root, single = built
    robot = merged_robots(read_info(root))["lbr"]
    env = XekbcPyBulletEnvConfig(
        robot="lbr", policy_path=str(ibc_checkpoint), dataset_root=str(single.datasets["lbr"])
    )
    assert env.features["action"].shape == (len(robot.mask),)  # the policy's action is the shared vector
    observe, act = env.get_env_processors()
    q = torch.rand(2, len(robot.indices))
    out = observe({OBS_STATE: q, "task": ["track", "track"]})
    torch.testing.assert_close(out[OBS_STATE], torch.as_tensor(robot.shared(q.numpy().astype(float))))
    torch.testing.assert_close(out[EMBODIMENT], torch.as_tensor(robot.embodiment).expand(2, -1))
    shared = torch.rand(2, len(robot.mask))
    torch.testing.assert_close(act({"action": shared})["action"], shared[:, list(robot.indices)])
    result = subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-eval"),
            f"--policy.path={ibc_checkpoint}",
            "--env.type=xekbc_pybullet",
            f"--env.policy_path={ibc_checkpoint}",
            "--env.robot=lbr",
            f"--env.dataset_root={single.datasets['lbr']}",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            "--env.render_width=64",
            "--env.render_height=48",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    overall = json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and 0 < overall["avg_max_reward"] <= 1


def test_xekbc_ibc_normalises_and_clips_each_frame_by_its_own_robot(built, ibc_checkpoint: Path) -> None:  # noqa: ANN001
    """The checkpoint's processors hold a row of statistics per robot: a frame is normalised with
    its robot's state range and its step goes back within that robot's speed and joint limits, 0
    where it has no joint; a body outside the set is refused."""
    import torch
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.normalisation import StatisticsError

    root, _ = built
    info = read_info(root)
    robots = merged_robots(info)
    config = XekbcIBCConfig.from_pretrained(ibc_checkpoint)
    pre, post = make_pre_post_processors(config, pretrained_path=str(ibc_checkpoint))
    (normaliser,) = [step for step in pre.steps if type(step).__name__ == "JointNormalizerStep"]
    statistics = normaliser.statistics
    assert statistics.robots == len(robots)
    frames = read_frames(info, ["observation.state", EMBODIMENT, ROBOT_ID])
    for robot in robots.values():
        own = frames[ROBOT_ID][:, 0] == robot.index
        q = frames["observation.state"][own]
        low, high = (getattr(statistics, key)[robot.index].numpy() for key in ("state_low", "state_high"))
        assert np.all(low[robot.mask] < q.min(axis=0)[robot.mask])
        assert np.all(high[robot.mask] > q.max(axis=0)[robot.mask])
        np.testing.assert_allclose(
            statistics.joint_upper[robot.index].numpy()[list(robot.indices)],
            np.float32(robot.joint_limits["upper"]),
        )
        assert np.all(statistics.joint_upper[robot.index].numpy()[~robot.mask] == 0)
        step_limit = statistics.step_limit[robot.index].numpy()  # one frame at the speed limits
        np.testing.assert_allclose(
            step_limit[list(robot.indices)],
            np.float32(robot.joint_limits["velocity"]) / np.float32(info.fps),
            rtol=1e-6,
        )
        assert np.all(step_limit[~robot.mask] == 0)
    # One batch holding a frame of each robot: each normalised by its own row, each clipped to its own limits.
    rows = [int(np.flatnonzero(frames[ROBOT_ID][:, 0] == robot.index)[0]) for robot in robots.values()]
    q = torch.as_tensor(frames["observation.state"][rows])
    body = torch.as_tensor(frames[EMBODIMENT][rows])
    out = pre({"observation.state": q, EMBODIMENT: body})
    index = torch.tensor([robot.index for robot in robots.values()])
    low, high = statistics.state_low[index], statistics.state_high[index]
    torch.testing.assert_close(out["observation.state"], 2 * (q - low) / (high - low) - 1)
    targets = post(torch.full_like(q, 1e4))  # a step far beyond every limit
    upper, step_limit = statistics.joint_upper[index], statistics.step_limit[index]
    assert torch.any(q + step_limit < upper)  # the speed limit binds somewhere
    torch.testing.assert_close(targets, torch.minimum(q + step_limit, upper))
    (target_step,) = [step for step in post.steps if type(step).__name__ == "JointTargetStep"]
    target_step.clip_to_speed_limits = False
    pre({"observation.state": q, EMBODIMENT: body})
    torch.testing.assert_close(post(torch.full_like(q, 1e4)), upper)
    with pytest.raises(StatisticsError, match="does not name one of the policy.s robots"):
        pre({"observation.state": q[:1], EMBODIMENT: torch.zeros_like(body[:1])})


def test_a_robot_outside_the_set_is_placed_in_the_layout_as_the_set_s_own_are(
    built,  # noqa: ANN001
    tmp_path: Path,
) -> None:
    """Placing each robot of the set again gives its own entries and body (without its id); a robot
    with more units than the layout keeps the units that share most slots and holds the others."""
    from lerobot_xekbc.datasets.placement import place_robot

    info = read_info(built[0])
    for name, robot in merged_robots(info).items():
        placed = place_robot(info.cross_embodiment, load_card(name))
        assert placed.indices == robot.indices and placed.free == ()
        assert np.all(placed.embodiment[: len(ROBOTS)] == 0)
        np.testing.assert_array_equal(placed.embodiment[len(ROBOTS) :], robot.embodiment[len(ROBOTS) :])
    seq = synthesize_demo("circle", frames=30, laps=0.5, seed=0).sequence
    demo = write_trc(seq, tmp_path / "circle.trc", units="mm")
    report = build_datasets(
        [demo], ["nao", "amir"], tmp_path / "out", BuildOptions(progress=False, merge=True)
    )
    (root,) = report.datasets.values()
    three_units = read_info(root).cross_embodiment
    lbr = load_card("lbr")
    assert lbr.K.units == 4 and three_units["units"] == 3
    placed = place_robot(three_units, lbr)
    assert len(placed.placed) + len(placed.free) == lbr.K.dof and placed.free
    assert len(set(placed.indices)) == len(placed.indices) and max(placed.indices) < placed.size
    q = np.linspace(-0.5, 0.5, lbr.K.dof)
    hold = np.full(lbr.K.dof, 0.25)
    back = placed.joints(placed.shared(q), hold)
    np.testing.assert_allclose(back[list(placed.placed)], q[list(placed.placed)], atol=1e-6)
    np.testing.assert_array_equal(back[list(placed.free)], hold[list(placed.free)])


@pytest.fixture(scope="module")
def outside(tmp_path_factory) -> Path:  # noqa: ANN001
    """The own dataset of a robot outside the set (mh5), from the same demo."""
    root = tmp_path_factory.mktemp("outside")
    options = BuildOptions(progress=False, **COMMAND_DEFAULTS)  # as the merged one, by build-dataset
    return build_datasets([bundled_demo()], ["mh5"], root, options).datasets["mh5"]


def test_sim_eval_drives_a_robot_outside_the_set_zero_shot(
    built,  # noqa: ANN001
    ibc_checkpoint: Path,
    outside: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """--zero-shot places the robot, fits its statistics row from its own dataset, and feeds the
    policy its state at its entries with a body that names none of the set; a robot of the set is
    refused, and without --zero-shot the robot outside is."""
    from lerobot_xekbc.datasets.placement import place_robot
    from lerobot_xekbc.sim.controllers import PolicyController
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval

    root, single = built
    fed: list[dict] = []
    pre = PolicyController.check_robot

    def spy(self, card) -> None:  # noqa: ANN001
        pre(self, card)
        inner = self.pre
        self.pre = lambda observation: fed.append(dict(observation)) or inner(observation)

    monkeypatch.setattr(PolicyController, "check_robot", spy)
    options = SimEvalOptions(record=False, snapshots=False, progress=False, zero_shot=True)
    report = sim_eval(ibc_checkpoint, outside, tmp_path / "zero_shot", options)
    assert report.rollout.q.shape[1] == load_card("mh5").K.dof
    assert np.isfinite(report.metrics["aligned_distance_m"])
    placed = place_robot(read_info(root).cross_embodiment, load_card("mh5"))
    shared = np.stack([o["observation.state"].numpy()[0] for o in fed])
    np.testing.assert_allclose(
        shared[:, list(placed.indices)], report.rollout.observations[: len(shared)], atol=1e-6
    )
    assert np.all(shared[:, ~placed.mask] == 0)
    np.testing.assert_array_equal(fed[0][EMBODIMENT].numpy()[0], placed.embodiment)
    with pytest.raises(XekbcError, match="robot 'nao' is one of the policy's robots"):
        sim_eval(ibc_checkpoint, single.datasets["nao"], tmp_path / "nao", options)
    with pytest.raises(XekbcError, match="cannot drive robot 'mh5'"):
        sim_eval(ibc_checkpoint, outside, tmp_path / "refused", SimEvalOptions(progress=False))


def test_a_robot_outside_the_set_is_placed_and_fine_tuned_by_lerobot_train(
    built,  # noqa: ANN001
    ibc_checkpoint: Path,
    outside: Path,
    tmp_path: Path,
) -> None:
    """place-robot writes the robot's episodes in the set's layout (its chain angles exactly at its
    entries, 0 elsewhere, its body without an id) and the policy with the robot's statistics row;
    lerobot-train fine-tunes that copy on them and sim-eval --zero-shot drives the robot with the
    result; a robot of the set is refused, and an existing output is kept."""
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_pre_post_processors
    from safetensors.torch import load_file

    from lerobot_xekbc.datasets.placement import place_robot
    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.normalisation import fit_placed_robot
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval
    from lerobot_xekbc.sim.fine_tune import place_for_fine_tune

    root, single = built
    out = tmp_path / "placed"
    assert (
        main(["place-robot", "--policy", str(ibc_checkpoint), "--dataset", str(outside), "--out", str(out)])
        == 0
    )
    placed_root = out / "dataset" / "local" / "xekbc_placed_mh5"
    dataset = LeRobotDataset("local/xekbc_placed_mh5", root=placed_root)
    placed = place_robot(read_info(root).cross_embodiment, load_card("mh5"))
    own = read_frames(read_info(outside), ["observation.state", "action"])
    for key in ("observation.state", "action"):
        shared = _column(dataset, key)
        np.testing.assert_array_equal(shared[:, list(placed.indices)], own[key].astype(np.float32))
        assert np.all(shared[:, ~placed.mask] == 0)
    assert np.all(_column(dataset, EMBODIMENT) == placed.embodiment.astype(np.float32))
    config = XekbcIBCConfig.from_pretrained(out / "policy")
    pre, _ = make_pre_post_processors(config, pretrained_path=str(out / "policy"))
    (normaliser,) = [step for step in pre.steps if type(step).__name__ == "JointNormalizerStep"]
    assert normaliser.statistics.robots == len(ROBOTS) + 1
    row = fit_placed_robot(read_info(outside), placed, config.state_noise_std, config.bound_margin)
    for name, value in row.state_dict().items():
        torch.testing.assert_close(normaliser.statistics.state_dict()[name][-1], value)

    result = _train(
        [f"--policy.path={out / 'policy'}"], placed_root, tmp_path / "tuned", "local/xekbc_placed_mh5"
    )
    assert result.returncode == 0, result.stderr[-3000:]
    tuned = tmp_path / "tuned" / "checkpoints" / "000002" / "pretrained_model"
    before, after = load_file(ibc_checkpoint / "model.safetensors"), load_file(tuned / "model.safetensors")
    assert any(not torch.equal(before[key], after[key]) for key in before)
    options = SimEvalOptions(record=False, snapshots=False, progress=False, zero_shot=True)
    report = sim_eval(tuned, outside, tmp_path / "tuned_eval", options)
    assert report.rollout.q.shape[1] == load_card("mh5").K.dof and np.isfinite(
        report.metrics["aligned_distance_m"]
    )

    with pytest.raises(XekbcError, match="robot 'nao' is one of the policy's robots"):
        place_for_fine_tune(ibc_checkpoint, single.datasets["nao"], tmp_path / "nao")
    assert not (tmp_path / "nao").exists()
    with pytest.raises(XekbcError, match="already exist; pass --force"):
        place_for_fine_tune(ibc_checkpoint, outside, out)
    assert LeRobotDataset("local/xekbc_placed_mh5", root=placed_root).num_frames == dataset.num_frames
    lagged = tmp_path / "lagged"  # its previous-state column 4 frames back: not the policy's velocity
    shutil.copytree(outside, lagged)
    provenance = lagged / "meta" / "xekbc.json"
    provenance.write_text(json.dumps(json.loads(provenance.read_text()) | {"velocity_frames": 4}))
    frames = read_info(outside).velocity_frames  # the policy's, as its dataset's
    with pytest.raises(
        XekbcError, match=rf"q_\(t-4\).*velocity_frames is {frames}.*--velocity-frames {frames}"
    ):
        place_for_fine_tune(ibc_checkpoint, lagged, tmp_path / "lagged_out")
    assert not (tmp_path / "lagged_out").exists()


def test_a_lerobot_card_is_merged_in_its_joint_radians(tmp_path: Path) -> None:
    seq = synthesize_demo("circle", frames=30, laps=0.5, seed=0).sequence
    demo = write_trc(seq, tmp_path / "circle.trc", units="mm")
    options = BuildOptions(progress=False, merge=True, allow_infeasible=True)
    report = build_datasets([demo], ["nao", "so101"], tmp_path / "out", options)
    (root,) = report.datasets.values()
    info = read_info(root)
    robots = merged_robots(info)
    assert robots["so101"].card["lerobot"]["robot_type"]  # its [lerobot] table is kept
    assert info.cross_embodiment["robots"]["so101"]["units"] == "radians"
    frames = read_frames(info, ["observation.state"], list(robots["so101"].episodes))
    expected = retarget(load_demonstration(demo), "so101").imk.q[:-1]
    np.testing.assert_allclose(robots["so101"].joints(frames["observation.state"]), expected, atol=1e-6)


def test_merge_refusals(tmp_path: Path) -> None:
    with pytest.raises(XekbcError, match="at least two --robot"):
        build_datasets([bundled_demo()], ["nao"], tmp_path, BuildOptions(progress=False, merge=True))
    with pytest.raises(XekbcError, match="--arm both"):
        build_datasets(
            [bundled_demo()], ROBOTS, tmp_path, BuildOptions(progress=False, merge=True, bimanual=True)
        )
    single = tmp_path / "single"
    report = build_datasets(
        [write_trc(synthesize_demo("line", frames=20, seed=1).sequence, tmp_path / "l.trc", units="mm")],
        ["nao"],
        single,
        BuildOptions(progress=False),
    )
    with pytest.raises(DatasetError, match="not a cross-embodiment dataset"):
        merged_robots(read_info(report.datasets["nao"]))
