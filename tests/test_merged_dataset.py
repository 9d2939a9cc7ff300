"""One LeRobotDataset for several robots (build-dataset --merge), read and trained on with LeRobot's own code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from huggingface_hub import DatasetCard

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.cli.main import main
from lerobot_xekbc.datasets import read_frames, read_info
from lerobot_xekbc.datasets.reader import EMBODIMENT, ROBOT_ID, DatasetError, merged_robots
from lerobot_xekbc.demonstration import load_demonstration
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.skeleton import write_trc

ROBOTS = ["nao", "amir", "lbr"]
REPO_ID = "local/xekbc_merged_nao_amir_lbr"
ENV = {"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}


@pytest.fixture(scope="module")
def built(tmp_path_factory):  # noqa: ANN001, ANN201
    """The merged dataset (through the command) and each robot's own dataset of the same demo."""
    root = tmp_path_factory.mktemp("merged")
    robots = [arg for robot in ROBOTS for arg in ("--robot", robot)]
    command = ["build-dataset", str(bundled_demo()), *robots, "--merge", "--environment-state"]
    assert main([*command, "--out", str(root / "merged")]) == 0
    single = build_datasets(
        [bundled_demo()], ROBOTS, root / "single", BuildOptions(progress=False, environment_state=True)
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
        for key, merged in (("observation.state", state), ("action", action)):
            np.testing.assert_array_equal(robot.joints(merged[rows]), _column(own, key))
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


def _train(policy: list[str], root: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-train"),
            *policy,
            f"--dataset.repo_id={REPO_ID}",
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


def test_lerobot_trains_act_on_the_merged_dataset(built, tmp_path: Path) -> None:  # noqa: ANN001
    root, _ = built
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
    result = _train(act, root, tmp_path / "act")
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "act" / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()


def test_xekbc_ibc_refuses_the_merged_dataset_in_one_line(built, tmp_path: Path) -> None:  # noqa: ANN001
    root, _ = built
    result = _train(["--policy.type=xekbc_ibc"], root, tmp_path / "ibc")
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert str(root) in last and "cross-embodiment training is not supported yet" in last
    assert not (tmp_path / "ibc" / "checkpoints").exists()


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
