"""The clock input: each frame's time since its episode's start while training, the calls since
``reset()`` at run time, both over the dataset's longest episode."""

from __future__ import annotations

import json
from pathlib import Path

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

FPS = 30
SEED = 2  # without the clock this seed's AMIR policy stalls on take 5 (0.49 of the path size, pace 0.40)


def _clock_columns(policy) -> list[torch.Tensor]:  # noqa: ANN001
    """The clock entry of every state the search hands the energy, recorded as the policy runs."""
    seen: list[torch.Tensor] = []
    position = policy.config.robot_state_feature.shape[0]
    state_part = policy.energy.state_part

    def record(state: torch.Tensor) -> torch.Tensor:
        seen.append(state[..., 2 * position].detach().clone())
        return state_part(state)

    policy.energy.state_part = record
    return seen


def test_the_clock_spans_the_longest_episode_at_the_datasets_rate(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_xekbc.policy import XekbcIBCPolicy, make_xekbc_ibc_pre_post_processors

    meta = LeRobotDatasetMetadata(REPO_ID, root=write_dataset(tmp_path / "data", fps=FPS))
    config = small_config(meta, clock_input=True)
    make_xekbc_ibc_pre_post_processors(config, meta.stats, meta)
    assert config.clock_fps == FPS
    assert config.clock_seconds == pytest.approx(FRAMES_PER_EPISODE / FPS)
    times = torch.tensor([-1.0, 0.0, config.clock_seconds / 2, config.clock_seconds, 10.0])
    assert config.clock(times).squeeze(-1).tolist() == pytest.approx([-1.0, -1.0, 0.0, 1.0, 1.0])

    plain = XekbcIBCPolicy(small_config(meta))
    clocked = XekbcIBCPolicy(config)
    first = lambda policy: next(policy.energy.parameters()).shape  # noqa: E731
    assert first(clocked)[1] == first(plain)[1] + 1  # one more input to the energy

    set_by_hand = small_config(meta, clock_input=True, clock_seconds=5.0, clock_fps=60.0)
    make_xekbc_ibc_pre_post_processors(set_by_hand, meta.stats, meta)
    assert (set_by_hand.clock_seconds, set_by_hand.clock_fps) == (5.0, 60.0)  # kept
    with pytest.raises(ValueError, match="clock_seconds must be a positive number"):
        small_config(meta, clock_input=True, clock_seconds=0.0)


@pytest.mark.parametrize("template", ["demo", "so101", "nao", "lbr"])
def test_train_config_gives_the_clock_to_the_demos_templates_on_a_dataset_with_a_long_velocity(
    tmp_path: Path, template: str
) -> None:
    """A dataset built with a velocity over several frames (build-dataset's defaults) gets the clock
    from the demo and SO-101 templates; one built as the paper (one frame) and the paper's per-robot
    templates keep the paper's state."""
    from lerobot_xekbc.policy.schedule import CLOCKED_TEMPLATES, training_config
    from lerobot_xekbc.policy.schedule import template as template_file

    assert "clock_input" not in template_file(template)["policy"]  # the files keep the paper's state
    spanned, _ = training_config(template, "local/x", tmp_path, 480, velocity_frames=24)
    paper, _ = training_config(template, "local/x", tmp_path, 480, velocity_frames=1)
    assert spanned["policy"].get("clock_input", False) == (template in CLOCKED_TEMPLATES)
    assert "clock_input" not in paper["policy"]
    assert set(CLOCKED_TEMPLATES) == {"demo", "so101"}
    # the demo's policy on such a dataset also searches the average of its weights; the files and the
    # paper's state keep the last weights
    assert spanned["policy"].get("ema_decay") == (0.99 if template == "demo" else None)
    assert "ema_decay" not in paper["policy"] and "ema_decay" not in template_file(template)["policy"]


def test_a_training_batch_without_timestamps_is_refused(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.policy.modeling_xekbc_ibc import UnprocessedBatchError
    from lerobot_xekbc.policy.training import dataset_tensors, frame_timestamps, train_in_process
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    root = write_dataset(tmp_path / "data", fps=FPS)
    meta = LeRobotDatasetMetadata(REPO_ID, root=root)
    policy = PolicyWithProcessors.for_dataset(
        small_config(meta, clock_input=True, previous_state="window"), meta
    )
    states, actions = dataset_tensors(read_info(root, REPO_ID))
    window = {"observation.state": torch.stack((states[:4], states[:4]), 1), "action": actions[:4]}
    with pytest.raises(UnprocessedBatchError, match="'timestamp'"):
        policy.forward(window)
    loss, _ = policy.forward(window | {"timestamp": torch.zeros(4)})
    assert torch.isfinite(loss)

    timestamps = frame_timestamps(read_info(root, REPO_ID))
    assert timestamps[FRAMES_PER_EPISODE] == 0.0  # the second episode starts its own clock
    assert timestamps[FRAMES_PER_EPISODE - 1] == pytest.approx((FRAMES_PER_EPISODE - 1) / FPS)
    with pytest.raises(ValueError, match="timestamps"):  # two episodes: frame t is not at t / fps
        train_in_process(policy, states, actions, 1, 8, 0, previous=states)
    train_in_process(policy, states, actions, 1, 8, 0, previous=states, timestamps=timestamps)


@pytest.fixture(scope="module")
def nao_two_episodes(tmp_path_factory) -> Path:  # noqa: ANN001
    """The bundled demo for NAO as two episodes, of 3 s and 2 s."""
    from dataset_builders import BuildOptions, build_datasets
    from lerobot_xekbc.resources import bundled_demo

    options = BuildOptions(progress=False, segments=((0.0, 3.0), (3.0, 5.0)))
    root = tmp_path_factory.mktemp("nao_clock")
    return build_datasets([bundled_demo()], ["nao"], root, options).datasets["nao"]


def test_lerobot_train_feeds_the_clock_and_the_checkpoint_counts_its_calls(
    nao_two_episodes: Path, tmp_path: Path
) -> None:
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    run = lerobot_train(
        tmp_path,
        "run",
        *SMALL_TRAIN_OPTIONS,
        "--dataset.repo_id=local/xekbc_nao",
        f"--dataset.root={nao_two_episodes}",
        "--policy.clock_input=true",
    )
    assert run.returncode == 0, run.stderr[-3000:]
    folder = tmp_path / "run" / "checkpoints" / "last" / "pretrained_model"
    saved = json.loads((folder / "config.json").read_text())
    fps = read_info(nao_two_episodes).fps
    assert saved["clock_input"] is True and saved["clock_fps"] == fps
    assert saved["clock_seconds"] == pytest.approx(3.0, abs=1.5 / fps)  # the longer episode

    policy = PolicyWithProcessors.from_pretrained(folder)
    policy.eval()
    clocks = _clock_columns(policy.policy)
    state = torch.zeros(1, policy.config.robot_state_feature.shape[0])
    policy.reset()
    for _ in range(3):
        policy.select_action({"observation.state": state})
    policy.reset()
    policy.select_action({"observation.state": state})
    config = policy.config
    expected = [config.clock(torch.tensor(n / fps)).item() for n in (0, 1, 2, 0)]
    assert [float(c.flatten()[0]) for c in clocks] == pytest.approx(expected)
    for c in clocks:  # every candidate of a call sees the same clock
        assert torch.all(c == c.flatten()[0])

    clocks.clear()  # frames of a dataset in one batch: each row at its own timestamp
    seconds = torch.tensor([0.0, 0.5, 2.0])
    policy.select_action({"observation.state": state.repeat(3, 1), "timestamp": seconds})
    rows = clocks[0].reshape(3, -1)[:, 0]
    assert rows.tolist() == pytest.approx(config.clock(seconds).squeeze(-1).tolist())


def test_with_the_clock_amir_follows_a_real_looking_take_through_its_slow_turn(tmp_path: Path) -> None:
    """Take 5 of the real-looking captures (60 fps, a second person, gaps), built with
    ``build-dataset``'s defaults: its AMIR reference moves at 0.03-0.05 m/s for 2 s, where policies
    without the clock slowed with it and stopped (docs/policy.md, "A clock through slow turns"). The
    demo template, which takes the clock, trained for the template's epochs and rolled out by sim-eval."""
    from take_policies import sim_eval_on_take

    run = sim_eval_on_take(tmp_path, "amir", take=5, seed=SEED, template="demo")
    assert run.train["policy"]["clock_input"] is True
    assert run.config.clock_seconds == pytest.approx(run.seconds)
    metrics = run.metrics
    print(f"aligned {metrics['aligned_distance_normalised']:.3f}, pace {metrics['pace']:.2f}")
    assert metrics["follows"], (metrics["aligned_distance_normalised"], metrics["pace"])
