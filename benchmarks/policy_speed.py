"""xekbc_ibc speed on this CPU: select_action latency (batch 1, default sampler, through the pre- and
post-processors as a robot or LeRobot's evaluation calls it) and training throughput (samples/s at the
paper's batch 256 and 128 negatives, pre-processor included). Run:

    .venv/bin/python benchmarks/policy_speed.py [--dof 7] [--calls 300] [--steps 20] \
        [--set energy=quadratic --set counter_examples=model --set inference_iterations=6 ...]

``--side-by-side`` times, in one run and interleaved call by call (so that a shared machine's load
falls on every column alike), the policy at the public IBC reference's network shape (observation
10 = 5 joints and their velocities, action 5, MLP 4 x 256, 3 search rounds) against its lower
bound: a plain ``nn.Sequential`` of the same shape doing the same energy evaluations ((rounds + 1)
x N candidates at inference; 1 + 128 per sample in training, InfoNCE, backward and Adam) with no
sampling logic, at N = 256 and 1,024 samples:

    .venv/bin/python benchmarks/policy_speed.py --side-by-side [--calls 400] [--steps 30] [--run-length 20]

``--run-length R`` times each column in runs of R consecutive calls instead, as a control loop calls
one policy: its weights stay warm in the caches, where call by call every column evicts the others'.
"""

from __future__ import annotations

import argparse
import copy
import math
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from policy_rollout import overrides
from torch import nn

from lerobot_xekbc.ebm import SamplerConfig, info_nce_loss
from lerobot_xekbc.ebm.denormals import flush_denormals
from lerobot_xekbc.ebm.precision import cpu_has_bfloat16_arithmetic
from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy, fit_statistics
from lerobot_xekbc.policy.action_search import search
from lerobot_xekbc.policy.normalisation import STEP_STATS, VELOCITY_STATS
from lerobot_xekbc.policy.processor_xekbc_ibc import make_xekbc_ibc_pre_post_processors
from lerobot_xekbc.policy.with_processors import PolicyWithProcessors

GOAL_P50_MS = 5.0
# The public IBC reference's network: 10 observation and 5 action dimensions, MLP 4 x 256, 3 rounds.
REFERENCE_DOF, REFERENCE_SHAPE = 5, {"hidden_dim": 256, "num_layers": 4, "inference_iterations": 3}
SIDE_BY_SIDE_SAMPLES = (256, 1024)
GOAL_RATIO = 1.2
GOAL_BF16_SPEED_UP = 2.0
BATCH = 256


def cpu_model() -> str:
    """The CPU's model name, from /proc/cpuinfo where there is one."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def make_policy(dof: int, options: dict) -> PolicyWithProcessors:
    """An untrained xekbc_ibc policy over ``dof`` joints within +-1 rad, steps within +-0.05 rad."""
    feature = PolicyFeature(type=FeatureType.STATE, shape=(dof,))
    config = XekbcIBCConfig(
        input_features={"observation.state": feature},
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(dof,))},
        device="cpu",
        **options,
    )
    ones = np.ones(dof)
    stats = {
        "observation.state": {"min": -ones, "max": ones},
        STEP_STATS: {"min": -0.05 * ones, "max": 0.05 * ones, "mean": 0 * ones},
        VELOCITY_STATS: {"min": -0.05 * ones, "max": 0.05 * ones},
    }
    statistics_ = fit_statistics(stats, dof, config.state_noise_std, config.bound_margin)
    return PolicyWithProcessors(
        XekbcIBCPolicy(config), *make_xekbc_ibc_pre_post_processors(config, statistics=statistics_)
    )


def training_batch(dof: int, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    """A raw training batch of ``BATCH`` two-frame windows and their next positions."""
    window = torch.rand((BATCH, 2, dof), generator=generator) * 2 - 1
    step = 0.05 * (torch.rand((BATCH, dof), generator=generator) * 2 - 1)
    return {"observation.state": window, "action": window[:, 1] + step}


def interleaved(
    contenders: dict[str, Callable[[], object]], calls: int, warmup: int = 10, run_length: int = 1
) -> dict:
    """Milliseconds per call of every contender (name -> list), timed in turn: call by call, or in
    runs of ``run_length`` consecutive calls (as a control loop calls one policy, its weights warm in
    the caches), ``calls`` in all."""
    for _ in range(warmup):
        for run in contenders.values():
            run()
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(math.ceil(calls / run_length)):
        for name, run in contenders.items():
            for _ in range(run_length):
                start = time.perf_counter()
                run()
                times[name].append(1000 * (time.perf_counter() - start))
    return times


def default_mode(args: argparse.Namespace) -> None:
    """select_action latency and training throughput of the configured policy."""
    torch.manual_seed(0)
    policy = make_policy(args.dof, overrides(args.set))
    config = policy.config
    cpu = cpu_model()
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, {cpu}; {config.energy} energy, MLP "
        f"{config.num_layers} x {config.hidden_dim}, {args.dof} joints; sampler {config.inference_samples} "
        f"samples x {config.inference_iterations} iterations ({config.inference})"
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
        f"{'met' if p50 < GOAL_P50_MS else 'not met'}) [{cpu}]"
    )
    policy.train()
    optimiser = torch.optim.Adam(policy.parameters(), lr=config.optimizer_lr)
    batch = training_batch(args.dof)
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
        f"{1000 * seconds / args.steps:.0f} ms per step [{cpu}]"
    )


def inference_contenders(samples: int, options: dict) -> dict[str, Callable[[], object]]:
    """At ``samples`` candidates: select_action (through the processors, fp32 and bf16), the policy's
    own ``select_action`` on a batch its pre-processor made (what LeRobot's loops call between the
    processors), the bare search of both methods, and the plain MLP (the energy's own ``nn.Sequential`` on the concatenated
    inputs) doing the same energy evaluations, all with one set of weights."""
    contenders: dict[str, Callable[[], object]] = {}
    dof = REFERENCE_DOF
    state = torch.zeros(1, dof)
    plain: nn.Module | None = None
    for method in ("importance_sampling", "softmax_resampling"):
        for dtype in ("float32", "bfloat16"):
            torch.manual_seed(0)
            policy = make_policy(
                dof,
                {
                    **REFERENCE_SHAPE,
                    **options,
                    "inference_samples": samples,
                    "inference": method,
                    "inference_dtype": dtype,
                },
            )
            if plain is None:  # every column evaluates the same weights, warm in the cache alike
                plain = policy.policy.energy.net.eval()
                shared = policy.policy.energy
            policy.policy.energy = shared
            policy.eval()
            policy.reset()

            def select(policy: PolicyWithProcessors = policy) -> object:
                return policy.select_action({"observation.state": state})

            contenders[f"select_action, {method}, {dtype}"] = select
            if dtype == "float32":
                processed = policy.pre({"observation.state": state})

                def policy_only(policy: PolicyWithProcessors = policy, batch: dict = processed) -> object:
                    return policy.policy.select_action(batch)

                contenders[f"policy.select_action (processed batch), {method}, float32"] = policy_only
                energy, config = policy.policy.energy, policy.config
                sampler = SamplerConfig(
                    samples, config.inference_iterations, config.sigma, config.sigma_shrink
                )
                bare_state, mean_step = torch.zeros(1, 2 * dof), torch.zeros(dof)

                def bare(
                    method: str = method,
                    energy: nn.Module = energy,
                    sampler: SamplerConfig = sampler,
                    state: torch.Tensor = bare_state,
                    mean_step: torch.Tensor = mean_step,
                ) -> object:
                    return search(method, energy, state, mean_step, sampler)

                contenders[f"bare search, {method}, float32"] = bare
                rounds = config.inference_iterations + 1
    inputs = torch.rand((1, samples, 3 * dof)) * 2 - 1

    @torch.no_grad()
    def plain_mlp() -> object:
        for _ in range(rounds):
            out = plain(inputs)
        return out

    contenders["plain MLP, same evaluations"] = plain_mlp
    return contenders


def training_contenders(options: dict, steps: int) -> dict[str, Callable[[], object]]:
    """One training step each: the policy (pre-processor, InfoNCE, backward, Adam) and a plain MLP
    doing the same InfoNCE evaluations, backward and Adam."""
    torch.manual_seed(0)
    policy = make_policy(REFERENCE_DOF, {**REFERENCE_SHAPE, **options})
    policy.train()
    optimiser = torch.optim.Adam(policy.parameters(), lr=policy.config.optimizer_lr)
    batch = training_batch(REFERENCE_DOF, torch.Generator().manual_seed(0))
    negatives = policy.config.num_negatives
    plain = copy.deepcopy(policy.policy.energy.net)
    plain_optimiser = torch.optim.Adam(plain.parameters(), lr=policy.config.optimizer_lr)
    inputs = torch.rand((BATCH, 1 + negatives, 3 * REFERENCE_DOF)) * 2 - 1

    def ours() -> object:
        loss, _ = policy.forward(batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        return loss

    def plain_step() -> object:
        energies = plain(inputs).squeeze(-1)
        loss = info_nce_loss(energies[:, 0], energies[:, 1:])
        plain_optimiser.zero_grad()
        loss.backward()
        plain_optimiser.step()
        return loss

    bf16_policy = copy.deepcopy(policy)
    bf16_optimiser = torch.optim.Adam(bf16_policy.parameters(), lr=policy.config.optimizer_lr)

    def ours_bf16() -> object:
        # what lerobot-train does with --policy.use_amp=true on a CPU: Accelerate's bf16 autocast
        with torch.autocast("cpu", dtype=torch.bfloat16):
            loss, _ = bf16_policy.forward(batch)
        bf16_optimiser.zero_grad()
        loss.backward()
        bf16_optimiser.step()
        return loss

    return {
        "training step, ours": ours,
        "training step, ours, bfloat16 autocast": ours_bf16,
        "training step, plain MLP": plain_step,
    }


def bf16_action_difference(samples: int, options: dict, states: int = 64) -> tuple[float, float]:
    """Largest and median |a_bf16 - a_fp32| (joint units, rad) of select_action over random states, one
    set of weights and one sampling seed per state: how far bf16 energies move the chosen action."""
    dof = REFERENCE_DOF
    policies = {}
    for dtype in ("float32", "bfloat16"):
        torch.manual_seed(0)
        policies[dtype] = make_policy(
            dof, {**REFERENCE_SHAPE, **options, "inference_samples": samples, "inference_dtype": dtype}
        )
    policies["bfloat16"].policy.energy = policies["float32"].policy.energy
    gaps = []
    generator = torch.Generator().manual_seed(1)
    for _ in range(states):
        state = torch.rand((1, dof), generator=generator) * 2 - 1
        actions = {}
        for dtype, policy in policies.items():
            policy.eval()
            policy.reset()
            torch.manual_seed(2)
            actions[dtype] = policy.select_action({"observation.state": state})
        gaps.append(float((actions["bfloat16"] - actions["float32"]).abs().max()))
    return max(gaps), statistics.median(gaps)


def side_by_side(args: argparse.Namespace) -> None:
    """The policy beside the plain MLP's arithmetic at the IBC reference's shape, in one run."""
    cpu, threads = cpu_model(), torch.get_num_threads()
    tag = f"{cpu}, {threads} threads"
    options = overrides(args.set)
    print(
        f"torch {torch.__version__}; {tag}; obs {2 * REFERENCE_DOF}, act {REFERENCE_DOF}, MLP "
        f"{REFERENCE_SHAPE['num_layers']} x {REFERENCE_SHAPE['hidden_dim']}, "
        f"{REFERENCE_SHAPE['inference_iterations']} rounds; {args.calls} interleaved calls per column"
        + (f", in runs of {args.run_length}" if args.run_length > 1 else ", one by one")
    )
    print("| N | path | p50 ms | p95 ms | p50 / plain MLP | CPU |")
    print("|---|---|---|---|---|---|")
    speed_ups: list[str] = []
    with flush_denormals():
        for samples in SIDE_BY_SIDE_SAMPLES:
            times = interleaved(
                inference_contenders(samples, options), args.calls, run_length=args.run_length
            )
            floor = statistics.median(times["plain MLP, same evaluations"])
            for name, values in times.items():
                p50, p95 = np.percentile(values, [50, 95])
                print(f"| {samples} | {name} | {p50:.2f} | {p95:.2f} | {p50 / floor:.2f} | {tag} |")
            for method in ("importance_sampling", "softmax_resampling"):
                ratio = statistics.median(times[f"select_action, {method}, float32"]) / statistics.median(
                    times[f"select_action, {method}, bfloat16"]
                )
                speed_ups.append(f"select_action {method} at N = {samples:,}: {ratio:.2f}x")
        times = interleaved(training_contenders(options, args.steps), args.steps, warmup=3)
    floor = statistics.median(times["training step, plain MLP"])
    training_ratio = statistics.median(times["training step, ours"]) / statistics.median(
        times["training step, ours, bfloat16 autocast"]
    )
    speed_ups.append(f"training samples/s: {training_ratio:.2f}x")
    print()
    print(
        f"| training, batch {BATCH}, 128 counter-examples | ms per step (p50) | samples/s | / plain MLP | CPU |"
    )
    print("|---|---|---|---|---|")
    for name, values in times.items():
        p50 = statistics.median(values)
        print(f"| {name} | {p50:.0f} | {1000 * BATCH / p50:,.0f} | {floor / p50:.2f} | {tag} |")
    print(f"(goal: fp32 select_action p50 at most {GOAL_RATIO}x the plain MLP at N = 256 and 1,024)")
    hardware = {True: "has", False: "has no", None: "may have"}[cpu_has_bfloat16_arithmetic()]
    print(
        f"bfloat16 over float32 in this run ({cpu}, which {hardware} bfloat16 arithmetic; goal where it "
        f"has: at least {GOAL_BF16_SPEED_UP}x each): " + "; ".join(speed_ups)
    )
    for samples in SIDE_BY_SIDE_SAMPLES:
        worst, median = bf16_action_difference(samples, options)
        print(
            f"bf16 vs fp32 select_action at N = {samples}, 64 random states, one sampling seed: "
            f"|a_bf16 - a_fp32| median {median:.2e}, max {worst:.2e} rad"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dof", type=int, default=7)
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument(
        "--run-length",
        type=int,
        default=1,
        help="--side-by-side: consecutive select_action calls of one column per turn (default 1: call by call)",
    )
    parser.add_argument(
        "--side-by-side",
        action="store_true",
        help="the IBC reference's shape at 256 and 1,024 samples beside a plain MLP's arithmetic",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="xekbc_ibc option over the defaults (repeatable)",
    )
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if args.side_by_side:
        side_by_side(args)
    else:
        default_mode(args)


if __name__ == "__main__":
    main()
