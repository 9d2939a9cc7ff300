"""xekbc_ibc's statistics in its processors: checkpoints from before the move choose the same actions,
training again gives the same policy, and LeRobot's loading code restores the statistics."""

from __future__ import annotations

import builtins
import json
import shutil
from pathlib import Path

import pytest
import torch
from policy_fixtures import (
    COMMON,
    RECIPES,
    REPO_ID,
    probe_sequence,
    probe_windows,
    training_batches,
    write_dataset,
)

FIXTURES = Path(__file__).parent / "fixtures" / "xekbc_ibc_v0"
RECORDED = json.loads((FIXTURES / "actions.json").read_text())


@pytest.fixture(scope="module")
def meta(tmp_path_factory):  # noqa: ANN001, ANN201
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata(REPO_ID, root=write_dataset(tmp_path_factory.mktemp("three") / "data"))


def _config(meta, recipe: str):  # noqa: ANN001, ANN202
    """The recorded recipe in today's configuration (its fraction/std pair as ``counter_examples``)."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.migration import migrate_policy_config

    features = dataset_to_policy_features(meta.features)
    return XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        **migrate_policy_config({**COMMON, **RECIPES[recipe]}),
    )


def _actions(policy) -> tuple[torch.Tensor, torch.Tensor]:  # noqa: ANN001
    """Targets for the probe windows, then for the probe frames fed one at a time."""
    policy.reset()
    windows = policy.select_action({"observation.state": probe_windows()})
    policy.reset()
    sequence = torch.cat([policy.select_action({"observation.state": q}) for q in probe_sequence()])
    return windows, sequence


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_a_converted_checkpoint_chooses_the_recorded_actions(recipe: str, tmp_path: Path) -> None:
    """Checkpoints written before the statistics moved into the processors (tests/fixtures), converted
    by ``lerobot_xekbc.policy.migration`` and loaded with LeRobot's code: the same targets, bit for bit,
    for two-frame windows and for frames fed one by one."""
    from lerobot_xekbc.policy.migration import main
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    assert main([str(FIXTURES / recipe), str(tmp_path / recipe)]) == 0
    windows, sequence = _actions(PolicyWithProcessors.from_pretrained(tmp_path / recipe))
    assert torch.equal(windows, torch.tensor(RECORDED[recipe]["window_actions"]))
    assert torch.equal(sequence, torch.tensor(RECORDED[recipe]["sequence_actions"]))
    saved = json.loads((tmp_path / recipe / "config.json").read_text())
    assert not any("negative_fraction" in key for key in saved)


def test_an_unconverted_checkpoint_is_refused_naming_the_conversion(tmp_path: Path) -> None:
    from lerobot.configs.policies import PreTrainedConfig

    from lerobot_xekbc.policy import XekbcIBCPolicy
    from lerobot_xekbc.policy.migration import MigrationError, migrate_checkpoint
    from lerobot_xekbc.policy.modeling_xekbc_ibc import LegacyCheckpointError

    config = PreTrainedConfig.from_pretrained(migrate_checkpoint(FIXTURES / "mlp_uniform", tmp_path / "new"))
    with pytest.raises(
        LegacyCheckpointError, match=r"model.safetensors: .*python -m lerobot_xekbc.policy.migration"
    ):
        XekbcIBCPolicy.from_pretrained(FIXTURES / "mlp_uniform", config=config)
    with pytest.raises(MigrationError, match="no statistics buffers"):
        migrate_checkpoint(tmp_path / "new", tmp_path / "again")
    assert not (tmp_path / "again").exists()


@pytest.mark.parametrize("recipe", sorted(RECIPES))
def test_training_the_recorded_recipe_again_gives_the_same_policy(recipe: str, meta) -> None:  # noqa: ANN001
    """The recorded checkpoints' training (same seed, data and batches) with today's code, batches
    through the pre-processor as ``lerobot-train`` feeds them: the same targets, bit for bit."""
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    torch.manual_seed(0)
    policy = PolicyWithProcessors.for_dataset(_config(meta, recipe), meta)
    optimiser = torch.optim.Adam(policy.parameters(), lr=policy.config.optimizer_lr)
    policy.train()
    for batch in training_batches():
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    policy.eval()
    windows, _ = _actions(policy)
    assert torch.equal(windows, torch.tensor(RECORDED[recipe]["window_actions"]))
    statistics = policy.pre.steps[-1].statistics
    for name, old in (
        ("state_low", "state_low"),
        ("velocity_scale", "velocity_scale"),
        ("step_high", "action_high"),
    ):
        assert torch.equal(getattr(statistics, name), torch.tensor(RECORDED[recipe]["bounds"][old])), name


def test_a_saved_checkpoint_reloads_its_statistics_and_actions_with_lerobot(meta, tmp_path: Path) -> None:  # noqa: ANN001
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.processor import RelativeActionsProcessorStep

    from lerobot_xekbc.policy.processor_steps import JointNormalizerStep, JointTargetStep
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

    torch.manual_seed(0)
    policy = PolicyWithProcessors.for_dataset(_config(meta, "quadratic_model"), meta)
    policy.eval()
    policy.save_pretrained(tmp_path / "ckpt")
    assert "pip install lerobot_policy_xekbc" in (tmp_path / "ckpt" / "README.md").read_text()
    path = str(tmp_path / "ckpt")
    config = PreTrainedConfig.from_pretrained(path)
    loaded = get_policy_class(config.type).from_pretrained(path, config=config)
    pre, post = make_pre_post_processors(loaded.config, pretrained_path=path)
    reloaded = PolicyWithProcessors(loaded, pre, post)
    for step in (JointNormalizerStep, JointTargetStep):
        ours = next(s for s in policy.pre.steps + policy.post.steps if isinstance(s, step))
        theirs = next(s for s in pre.steps + post.steps if isinstance(s, step))
        for name, tensor in ours.statistics.state_dict().items():
            assert torch.equal(tensor, theirs.statistics.state_dict()[name]), (step, name)
    assert torch.isfinite(theirs.statistics.joint_upper).all()  # meta/xekbc.json's limits came along
    # LeRobot rewired the target step to the reloaded pre-processor's state cache, which stays disabled
    # (lerobot-rollout's synchronous engine refuses enabled relative-action steps).
    cache = next(s for s in pre.steps if isinstance(s, RelativeActionsProcessorStep))
    assert theirs.relative_step is cache and not cache.enabled
    for a, b in zip(_actions(policy), _actions(reloaded), strict=True):
        assert torch.equal(a, b)


def test_statistics_come_from_the_metadata_when_the_frames_are_not_there(meta, tmp_path: Path) -> None:  # noqa: ANN001
    """A dataset whose LeRobot statistics hold the joint steps (as a streamed one would, without local
    frames) gives the statistics the frames give; one without them gets bounds from the speed limits."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from policy_fixtures import frames

    from lerobot_xekbc.policy.normalisation import STEP_STATS, VELOCITY_STATS, fit_statistics
    from lerobot_xekbc.policy.processor_xekbc_ibc import statistics_for

    config = _config(meta, "mlp_uniform")
    from_frames = statistics_for(config, meta.stats, meta)
    remote = tmp_path / "remote"
    shutil.copytree(meta.root / "meta", remote / "meta")
    provenance = json.loads((remote / "meta" / "xekbc.json").read_text())
    provenance["joint_limits"]["velocity"] = [3.0, 3.0, 3.0]
    (remote / "meta" / "xekbc.json").write_text(json.dumps(provenance))
    streamed = LeRobotDatasetMetadata(REPO_ID, root=remote)
    states, actions, episodes = frames()
    step = (actions - states).numpy()
    same = (episodes[1:] == episodes[:-1]).numpy()
    velocity = (states[1:] - states[:-1]).numpy()[same]
    stats = dict(streamed.stats) | {
        STEP_STATS: {"min": step.min(0), "max": step.max(0), "mean": step.mean(0)},
        VELOCITY_STATS: {"min": velocity.min(0), "max": velocity.max(0)},
    }
    from_stats = statistics_for(config, stats, streamed)
    for name, tensor in from_frames.state_dict().items():
        if name != "step_limit":  # the copy states speed limits
            assert torch.equal(tensor, from_stats.state_dict()[name]), name
    assert torch.allclose(from_stats.step_limit, torch.full((3,), 0.1))  # 3 rad/s at 30 fps
    estimated = fit_statistics(streamed.stats, 3, config.state_noise_std, config.bound_margin, None)
    assert not torch.isfinite(estimated.joint_upper).any()
    from lerobot_xekbc.policy.normalisation import dataset_info

    with_limits = fit_statistics(streamed.stats, 3, 0.0, 0.0, dataset_info(streamed))
    assert torch.allclose(with_limits.step_high, torch.full((3,), 0.1))  # 3 rad/s at 30 fps


def test_the_policy_reads_no_files_when_it_is_built(meta, monkeypatch) -> None:  # noqa: ANN001
    from lerobot_xekbc.policy import XekbcIBCPolicy

    config = _config(meta, "mlp_model")

    def refuse(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        raise AssertionError(f"opened {args[:1]}")

    monkeypatch.setattr(builtins, "open", refuse)
    monkeypatch.setattr(Path, "open", refuse)
    XekbcIBCPolicy(config, dataset_stats=meta.stats, dataset_meta=meta)


def test_the_policy_refuses_a_batch_that_skipped_its_pre_processor(meta) -> None:  # noqa: ANN001
    from lerobot_xekbc.policy import XekbcIBCPolicy
    from lerobot_xekbc.policy.modeling_xekbc_ibc import UnprocessedBatchError

    policy = XekbcIBCPolicy(_config(meta, "mlp_uniform"))
    with pytest.raises(UnprocessedBatchError, match="pass it through the policy's pre-processor"):
        policy.select_action({"observation.state": torch.zeros(1, 3)})


def test_the_model_card_says_how_to_install_the_plugin_and_what_the_policy_expects(meta) -> None:  # noqa: ANN001
    from lerobot_xekbc.policy import XekbcIBCPolicy

    policy = XekbcIBCPolicy(_config(meta, "quadratic_model"))
    card = policy.generate_model_card("someone/three_joints", "xekbc_ibc", None, None, dataset_meta=meta)
    text = str(card)
    assert "pip install lerobot_policy_xekbc" in text
    assert "`observation.state` | (3,) | joint positions, rad (shoulder, elbow, wrist)" in text
    assert "Energy: `quadratic`" in text and "counter-examples: `model`" in text
    assert card.data.library_name == "lerobot" and "lerobot_policy_xekbc" in card.data.tags
    assert "s_t = (q_t, q_t - q_(t-1))" in text and "keeps the previous frame" in text
    config = _config(meta, "quadratic_model")
    config.velocity_frames = 4
    spanned = str(XekbcIBCPolicy(config).generate_model_card("someone/three_joints", "xekbc_ibc", None, None))
    assert "s_t = (q_t, (q_t - q_(t-4)) / 4)" in spanned and "keeps the last 4 frames" in spanned
    assert "time since `reset()`" not in spanned
    config.clock_input, config.clock_seconds, config.clock_fps = True, 8.0, 60.0
    clocked = str(XekbcIBCPolicy(config).generate_model_card("someone/three_joints", "xekbc_ibc", None, None))
    assert "the time since `reset()` over 8 s, counted in calls at 60 Hz" in clocked


def test_the_simulator_names_the_conversion_for_an_older_checkpoint(tmp_path: Path) -> None:
    from lerobot_xekbc.errors import XekbcError
    from lerobot_xekbc.policy.migration import main
    from lerobot_xekbc.sim.checkpoint import read_checkpoint

    old = FIXTURES / "mlp_model"
    with pytest.raises(XekbcError, match=r"older format .*python -m lerobot_xekbc.policy.migration"):
        read_checkpoint(old)
    assert main([str(old), str(tmp_path / "new")]) == 0
    assert read_checkpoint(tmp_path / "new").policy_type == "xekbc_ibc"
