"""xekbc_ibc fed its own actions (no simulator): joint RMSE to the demonstration over the RMSE of
holding the first pose, per training seed (goal: below 0.5). Run:

    .venv/bin/python benchmarks/policy_rollout.py [--robot nao] [--steps 300] [--seeds 1000 1 2 3 4 5] \
        [--set state_noise_std=0.005 --set num_negatives=256 ...]

Trains the demo network (128 x 3) in-process on a dataset built from the bundled demo, with the
trainer's batch of 256 and LeRobot's two-frame observation window, then rolls out from the
episode's first state.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy
from lerobot_xekbc.policy.rollout import compare_with_hold, dataset_frames, own_action_rollout, train_in_process
from lerobot_xekbc.resources import bundled_demo

GOAL_RATIO = 0.5


def overrides(pairs: list[str]) -> dict:
    """``KEY=VALUE`` pairs as XekbcIBCConfig fields, each converted to the field's type."""
    defaults = {f.name: f.default for f in dataclasses.fields(XekbcIBCConfig) if not isinstance(f.default, dataclasses._MISSING_TYPE)}
    values = {}
    for pair in pairs:
        key, _, text = pair.partition("=")
        if key not in defaults:
            raise SystemExit(f"--set {pair}: unknown xekbc_ibc option '{key}'")
        kind = type(defaults[key]) if defaults[key] is not None else float
        values[key] = (text.lower() in ("1", "true")) if kind is bool else kind(text)
    return values


def rollout_ratio(root: Path, repo_id: str, steps: int, seed: int, options: dict) -> tuple[float, float]:
    """(rollout RMSE / hold RMSE, training seconds) for one training seed."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    meta = LeRobotDatasetMetadata(repo_id, root=root)
    states, actions = dataset_frames(repo_id, root)
    features = dataset_to_policy_features(meta.features)
    torch.manual_seed(seed)
    config = XekbcIBCConfig(input_features={"observation.state": features["observation.state"]},
                            output_features={"action": features["action"]}, device="cpu", inference_seed=0, **options)  # fmt: skip
    policy = XekbcIBCPolicy(config, dataset_stats=meta.stats, dataset_meta=meta)
    start = time.perf_counter()
    train_in_process(policy, states, actions, steps, batch_size=256, seed=seed)
    seconds = time.perf_counter() - start
    comparison = compare_with_hold(own_action_rollout(policy, states).numpy(), states.numpy())
    return comparison.ratio, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="nao")
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1000, 1, 2, 3, 4, 5])
    parser.add_argument("--set", action="append", default=["hidden_dim=128", "num_layers=3"], metavar="KEY=VALUE",
                        help="xekbc_ibc option (repeatable; default: the demo network 128 x 3)")
    args = parser.parse_args()
    options = overrides(args.set)
    with tempfile.TemporaryDirectory() as tmp:
        root = build_datasets([bundled_demo()], [args.robot], Path(tmp), BuildOptions(progress=False)).datasets[args.robot]
        results = [rollout_ratio(root, f"local/xekbc_{args.robot}", args.steps, seed, options) for seed in args.seeds]
    ratios = [r for r, _ in results]
    print(f"{args.robot}, {args.steps} steps, {options}: rollout / hold = "
          + " / ".join(f"{r:.2f}" for r in ratios) + f" (seeds {args.seeds}; median {np.median(ratios):.2f}; goal < {GOAL_RATIO}); "
          f"{np.mean([s for _, s in results]):.1f} s training per seed")  # fmt: skip


if __name__ == "__main__":
    main()
