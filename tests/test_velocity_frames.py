"""A velocity over k frames: LeRobot's window, the policy's own memory at run time, and the checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from policy_fixtures import (
    FRAMES_PER_EPISODE,
    REPO_ID,
    SMALL_TRAIN_OPTIONS,
    lerobot_train,
    small_config,
    write_dataset,
)

FRAMES = 3


def test_lerobots_window_reaches_k_frames_back_within_each_episode(tmp_path: Path) -> None:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    root = write_dataset(tmp_path / "recorded")
    meta = LeRobotDatasetMetadata(REPO_ID, root=root)
    config = small_config(meta, previous_state="window", velocity_frames=FRAMES)
    assert config.observation_delta_indices == [-FRAMES, 0]
    windowed = LeRobotDataset(REPO_ID, root=root, delta_timestamps=resolve_delta_timestamps(config, meta))
    plain = LeRobotDataset(REPO_ID, root=root)
    episode = FRAMES_PER_EPISODE
    for index in (0, 1, 2, 3, 10, episode - 1, episode, episode + 1, episode + 3, 2 * episode - 1):
        episode_start = episode * (index // episode)
        window = windowed[index]["observation.state"]
        assert window.shape == (2, 3)
        assert torch.equal(window[1], plain[index]["observation.state"]), index
        back = max(index - FRAMES, episode_start)  # LeRobot pads with the episode's first frame
        assert torch.equal(window[0], plain[back]["observation.state"]), index


def test_frame_by_frame_velocity_is_the_windows_velocity(tmp_path: Path) -> None:
    """At run time the policy keeps the last k frames itself: a rollout's picks equal the picks from
    the windows (q_(t-k), q_t) LeRobot trains on, the first frame standing in before the start."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    meta = LeRobotDatasetMetadata(REPO_ID, root=write_dataset(tmp_path / "recorded"))
    torch.manual_seed(0)
    config = small_config(
        meta, previous_state="window", velocity_frames=FRAMES, energy="quadratic", inference="minimum"
    )
    policy = PolicyWithProcessors.for_dataset(config, meta)
    policy.eval()
    with torch.no_grad():  # a state-dependent minimum, so that the velocity input shows
        for parameter in policy.parameters():
            parameter.add_(0.3 * torch.randn_like(parameter))
    states = torch.from_numpy(0.4 * np.sin(np.linspace(0, 2, 25)[:, None] + [0.0, 1.0, 2.0])).float()

    policy.reset()
    rollout = torch.cat([policy.select_action({"observation.state": q[None]}) for q in states])
    back = (torch.arange(len(states)) - FRAMES).clamp_min(0)
    policy.reset()
    windows = policy.select_action({"observation.state": torch.stack((states[back], states), 1)})
    assert torch.allclose(rollout, windows, atol=1e-5)

    lag_one = small_config(meta, energy="quadratic", inference="minimum")
    one = PolicyWithProcessors.for_dataset(lag_one, meta)
    one.policy.load_state_dict(policy.policy.state_dict())
    one.eval()
    one.reset()
    single = torch.cat([one.select_action({"observation.state": q[None]}) for q in states])
    assert not torch.allclose(single, rollout, atol=1e-4)  # the span changes the velocity it sees


@pytest.fixture(scope="module")
def nao_k(tmp_path_factory) -> Path:  # noqa: ANN001
    """The bundled demo for NAO in two episodes, its previous-state column ``FRAMES`` frames back."""
    from dataset_builders import BuildOptions, build_datasets
    from lerobot_xekbc.resources import bundled_demo

    options = BuildOptions(progress=False, segments=((0.0, 3.0), (3.0, 6.0)), velocity_frames=FRAMES)
    root = tmp_path_factory.mktemp("nao_k")
    return build_datasets([bundled_demo()], ["nao"], root, options).datasets["nao"]


def test_the_previous_state_column_holds_the_state_k_frames_back_as_lerobots_window(nao_k: Path) -> None:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_xekbc.datasets import PREVIOUS_STATE, read_info

    info = read_info(nao_k)
    assert info.velocity_frames == FRAMES and info.provenance["velocity_frames"] == FRAMES
    assert info.episodes == 2
    config = small_config(info.meta, previous_state="window", velocity_frames=FRAMES)
    windowed = LeRobotDataset(
        info.repo_id, root=nao_k, delta_timestamps=resolve_delta_timestamps(config, info.meta)
    )
    plain = LeRobotDataset(info.repo_id, root=nao_k)
    second = int(info.meta.episodes["dataset_from_index"][1])
    for index in (0, 1, FRAMES, FRAMES + 5, second - 1, second, second + 1, second + FRAMES, len(plain) - 1):
        frame = plain[index]
        assert torch.equal(frame[PREVIOUS_STATE], windowed[index]["observation.state"][0]), index
    assert torch.equal(plain[second][PREVIOUS_STATE], plain[second]["observation.state"])  # episode start
    assert torch.equal(plain[FRAMES + 5][PREVIOUS_STATE], plain[5]["observation.state"])


def _saved_frames(tmp_path: Path, name: str) -> int:
    saved = tmp_path / name / "checkpoints" / "last" / "pretrained_model" / "config.json"
    return json.loads(saved.read_text())["velocity_frames"]


def test_an_unset_span_follows_the_column_and_a_different_one_is_refused(nao_k: Path, tmp_path: Path) -> None:
    from lerobot_xekbc.cli.main import main as xekbc

    plain = (*SMALL_TRAIN_OPTIONS, "--dataset.repo_id=local/xekbc_nao", f"--dataset.root={nao_k}")
    followed = lerobot_train(tmp_path, "followed", *plain)
    assert followed.returncode == 0, followed.stderr[-3000:]
    assert _saved_frames(tmp_path, "followed") == FRAMES  # saved resolved, for the rollout

    refused = lerobot_train(tmp_path, "refused", *plain, "--policy.velocity_frames=1")
    assert refused.returncode != 0
    assert f"q_(t-{FRAMES})" in refused.stderr and f"--policy.velocity_frames={FRAMES}" in refused.stderr
    assert not (tmp_path / "refused" / "checkpoints").exists()

    config = tmp_path / "train.json"
    assert xekbc(["train-config", str(nao_k), "--template", "demo", "--out", str(config)]) == 0
    options = json.loads(config.read_text())
    assert options["policy"]["velocity_frames"] == FRAMES
    trained = lerobot_train(tmp_path, "trained", f"--config_path={config}")
    assert trained.returncode == 0, trained.stderr[-3000:]
    assert _saved_frames(tmp_path, "trained") == FRAMES


def test_a_policy_made_without_a_dataset_spans_one_frame(nao_k: Path) -> None:
    from lerobot_xekbc.datasets import read_info

    meta = read_info(nao_k).meta
    config = small_config(meta)
    assert config.velocity_frames is None and config.velocity_span == 1
    config.follow_dataset(FRAMES)
    assert config.velocity_frames == FRAMES
    window = small_config(meta, previous_state="window")
    window.follow_dataset(FRAMES)  # a window does not read the column
    assert window.velocity_frames == 1 and window.observation_delta_indices == [-1, 0]
    kept = small_config(meta, velocity_frames=2)
    kept.follow_dataset(FRAMES)
    assert kept.velocity_frames == 2


def test_velocity_frames_below_one_are_refused(nao_k: Path) -> None:
    from lerobot_xekbc.datasets import read_info

    with pytest.raises(ValueError, match="velocity_frames must be >= 1"):
        small_config(read_info(nao_k).meta, velocity_frames=0)


def test_auto_velocity_frames_span_0_4_s_at_the_datasets_rate(tmp_path: Path) -> None:
    import argparse

    from dataset_builders import BuildOptions, build_datasets
    from dataset_builders.schema import velocity_frames_at
    from lerobot_xekbc.cli.build_dataset_cmd import velocity_frames_value
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.errors import XekbcError
    from lerobot_xekbc.resources import bundled_demo

    assert [velocity_frames_at("auto", fps) for fps in (25, 30, 50, 2)] == [10, 12, 20, 1]
    assert velocity_frames_value("auto") == "auto" and velocity_frames_value("5") == 5
    for bad in ("0", "-2", "1.5", "fast"):
        with pytest.raises(argparse.ArgumentTypeError, match="an integer >= 1 or auto"):
            velocity_frames_value(bad)
    with pytest.raises(XekbcError, match="--velocity-frames must be"):
        build_datasets(
            [bundled_demo()], ["nao"], tmp_path / "bad", BuildOptions(progress=False, velocity_frames=0)
        )
    assert not (tmp_path / "bad").exists()  # refused before any work

    options = BuildOptions(progress=False, fps=20, segments=((0.0, 3.0),), velocity_frames="auto")
    root = build_datasets([bundled_demo()], ["nao"], tmp_path / "auto", options).datasets["nao"]
    info = read_info(root)
    assert info.fps == 20 and info.velocity_frames == 8
    assert "8 frames before" in (root / "README.md").read_text()
