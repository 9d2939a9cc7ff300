"""With ``state_noise_fps`` the training state noise stands for one control step's drift: it scales with
the dataset's rate."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from policy_fixtures import REPO_ID, small_config, write_dataset


def _processors(root: Path, **options):  # noqa: ANN003, ANN202
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_xekbc.policy import make_xekbc_ibc_pre_post_processors

    meta = LeRobotDatasetMetadata(REPO_ID, root=root)
    config = small_config(meta, previous_state="window", **options)
    pre, _ = make_xekbc_ibc_pre_post_processors(config, meta.stats, meta)
    return config, meta, pre


def _noise_and_statistics(pre):  # noqa: ANN001, ANN202
    from lerobot_xekbc.policy.processor_steps import JointNormalizerStep, StateNoiseStep

    noise = next(step for step in pre.steps if isinstance(step, StateNoiseStep))
    normaliser = next(step for step in pre.steps if isinstance(step, JointNormalizerStep))
    return noise.std, normaliser.statistics


@pytest.mark.parametrize(("fps", "noise"), [(30, 0.01), (100, 0.003), (15, 0.02)])
def test_the_noise_and_the_step_range_follow_the_frame_rate(tmp_path: Path, fps: int, noise: float) -> None:
    from lerobot_xekbc.policy.normalisation import dataset_info, fit_statistics

    config, meta, pre = _processors(write_dataset(tmp_path / "data", fps=fps), state_noise_fps=30.0)
    std, statistics = _noise_and_statistics(pre)
    assert std == pytest.approx(noise)
    expected = fit_statistics(meta.stats, 3, noise, config.bound_margin, dataset_info(meta))
    for name, tensor in expected.state_dict().items():
        assert torch.allclose(tensor, statistics.state_dict()[name]), name
    if fps != 30:  # the step range widens by the noise it is trained with
        at_30 = fit_statistics(meta.stats, 3, 0.01, config.bound_margin, dataset_info(meta))
        assert not torch.allclose(at_30.step_high, statistics.step_high)


def test_by_default_the_noise_holds_at_30_fps_none_keeps_it_and_a_bad_rate_is_refused(tmp_path: Path) -> None:
    _, _, pre = _processors(write_dataset(tmp_path / "data", fps=100))  # the default: 0.01 rad at 30 fps
    assert _noise_and_statistics(pre)[0] == pytest.approx(0.003)
    _, _, pre = _processors(tmp_path / "data", state_noise_fps=None)  # the same at every rate
    assert _noise_and_statistics(pre)[0] == pytest.approx(0.01)
    with pytest.raises(ValueError, match="state_noise_fps must be > 0 or None"):
        _processors(tmp_path / "data", state_noise_fps=0.0)
