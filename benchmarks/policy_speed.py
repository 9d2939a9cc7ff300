"""xekbc_ibc speed on this CPU: select_action latency (batch 1, default sampler, through the pre- and
post-processors as a robot or LeRobot's evaluation calls it) and training throughput (samples/s at the
paper's batch 256 and 128 negatives, pre-processor included). Run:

    .venv/bin/python benchmarks/policy_speed.py [--dof 7] [--calls 300] [--steps 20] \
        [--set energy=quadratic --set counter_examples=model --set inference_iterations=6 ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from policy_rollout import overrides

from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy, fit_statistics
from lerobot_xekbc.policy.normalisation import STEP_STATS, VELOCITY_STATS
from lerobot_xekbc.policy.processor_xekbc_ibc import make_xekbc_ibc_pre_post_processors
from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

GOAL_P50_MS = 5.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dof", type=int, default=7)
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="xekbc_ibc option over the defaults (repeatable)",
    )
    args = parser.parse_args()
    torch.manual_seed(0)
    feature = PolicyFeature(type=FeatureType.STATE, shape=(args.dof,))
    config = XekbcIBCConfig(
        input_features={"observation.state": feature},
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(args.dof,))},
        device="cpu",
        **overrides(args.set),
    )
    ones = np.ones(args.dof)
    stats = {  # joints within +-1 rad, steps within +-0.05 rad
        "observation.state": {"min": -ones, "max": ones},
        STEP_STATS: {"min": -0.05 * ones, "max": 0.05 * ones, "mean": 0 * ones},
        VELOCITY_STATS: {"min": -0.05 * ones, "max": 0.05 * ones},
    }
    statistics = fit_statistics(stats, args.dof, config.state_noise_std, config.bound_margin)
    policy = PolicyWithProcessors(
        XekbcIBCPolicy(config), *make_xekbc_ibc_pre_post_processors(config, statistics=statistics)
    )
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; {config.energy} energy, MLP {config.num_layers} x "
        f"{config.hidden_dim}, {args.dof} joints; sampler {config.inference_samples} samples x "
        f"{config.inference_iterations} iterations ({config.inference})"
    )
    policy.eval()
    policy.reset()
    state = torch.zeros(1, args.dof)
    for _ in range(20):
        policy.select_action({"observation.state": state})
    latencies = []
    for _ in range(args.calls):
        start = time.perf_counter()
        policy.select_action({"observation.state": state + 0.01 * torch.randn(1, args.dof)})
        latencies.append(1000 * (time.perf_counter() - start))
    p50, p95 = np.percentile(latencies, [50, 95])
    print(
        f"select_action batch 1: p50 {p50:.2f} ms, p95 {p95:.2f} ms (goal: p50 under {GOAL_P50_MS} ms: "
        f"{'met' if p50 < GOAL_P50_MS else 'not met'})"
    )
    policy.train()
    optimiser = torch.optim.Adam(policy.parameters(), lr=config.optimizer_lr)
    window = torch.rand(256, 2, args.dof) * 2 - 1
    batch = {"observation.state": window, "action": window[:, 1] + 0.05 * (torch.rand(256, args.dof) * 2 - 1)}
    for _ in range(3):
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    start = time.perf_counter()
    for _ in range(args.steps):
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    seconds = time.perf_counter() - start
    print(
        f"training (batch 256, {config.num_negatives} negatives, counter-examples {config.counter_examples}): "
        f"{args.steps * 256 / seconds:,.0f} samples/s, "
        f"{1000 * seconds / args.steps:.0f} ms per step"
    )


if __name__ == "__main__":
    main()
