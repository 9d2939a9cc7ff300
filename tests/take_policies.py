"""A policy trained on one of the real-looking takes (``test_executable_retargeting.capture_like``
with a second person, OpenPose 3D in mm read at 60 fps), built with ``xekbc build-dataset``'s
defaults, trained in-process with a template as ``xekbc train-config`` gives it, saved, and rolled
out by ``xekbc sim-eval``."""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import torch

TAKE_FPS = 60


class TakeRun(NamedTuple):
    """What training on a take used and what sim-eval measured."""

    train: dict  # the train-config file's content
    config: Any  # the policy's XekbcIBCConfig, resolved for the dataset
    seconds: float  # the take's length
    metrics: dict  # sim-eval's metrics.json


def sim_eval_on_take(
    tmp_path: Path, robot: str, take: int, seed: int, template: str, **options: object
) -> TakeRun:
    """The policy ``train-config --template TEMPLATE`` gives the take's dataset (``options`` over its
    policy options), trained from ``seed``, and sim-eval's measures of it."""
    from lerobot.utils.feature_utils import dataset_to_policy_features
    from test_executable_retargeting import add_spectator, capture_like

    from dataset_builders import BuildOptions, build_datasets
    from lerobot_xekbc.cli.build_dataset_cmd import (
        DATASET_SMOOTHING,
        DATASET_VELOCITY_FRAMES,
        dataset_retarget_params,
    )
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.demonstration import DemonstrationOptions
    from lerobot_xekbc.policy import XekbcIBCConfig
    from lerobot_xekbc.policy.schedule import training_config
    from lerobot_xekbc.policy.training import dataset_tensors, train_in_process
    from lerobot_xekbc.policy.with_processors import PolicyWithProcessors
    from lerobot_xekbc.sim.evaluate import SimEvalOptions, sim_eval
    from lerobot_xekbc.skeleton import write_openpose_folder

    folder = tmp_path / f"take{take}"
    write_openpose_folder(capture_like(seed=take), folder, prefix="take", units="mm")
    add_spectator(folder)
    reading = DemonstrationOptions(smoothing_hz=DATASET_SMOOTHING, reader_options={"fps": TAKE_FPS})
    build = BuildOptions(
        progress=False,
        demo_options=reading,
        velocity_frames=DATASET_VELOCITY_FRAMES,
        params=dataset_retarget_params(),
    )
    root = build_datasets([folder], [robot], tmp_path / "data", build).datasets[robot]
    info = read_info(root)
    train, schedule = training_config(
        template, info.repo_id, root, info.meta.total_frames, velocity_frames=info.velocity_frames
    )
    train["policy"] |= options
    features = dataset_to_policy_features(info.meta.features)
    torch.manual_seed(seed)
    config = XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        inference_seed=0,
        **{k: v for k, v in train["policy"].items() if k not in ("type", "push_to_hub")},
    )
    policy = PolicyWithProcessors.for_dataset(config, info.meta)
    states, actions = dataset_tensors(info)
    train_in_process(policy, states, actions, schedule.steps, schedule.batch_size, seed)
    checkpoint = tmp_path / "pretrained_model"
    policy.save_pretrained(checkpoint)
    report = sim_eval(
        checkpoint, root, tmp_path / "sim", SimEvalOptions(record=False, snapshots=False, progress=False)
    )
    return TakeRun(train, config, info.meta.total_frames / info.fps, report.metrics)
