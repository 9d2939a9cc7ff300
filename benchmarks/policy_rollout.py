"""xekbc_ibc fed its own actions (no simulator): joint RMSE to the demonstration over the RMSE of
holding the first pose, per training seed (goal: below 0.5); with ``--sim`` also closed loop in
PyBullet: the aligned distance to the IMK end-effector path over the path size (follows: <= 0.25),
and the path's RMS radius and length over the reference's. It also prints the teacher-forced step
error, the teacher-forced step along and across the demonstrated one, and the correction gain
(policy.offline_metrics). Run:

    .venv/bin/python benchmarks/policy_rollout.py [--robot nao] [--steps 600] [--batch-size 150] [--seeds 1000 1 2 3 4 5] \
        [--sim] [--set energy=mlp --set counter_examples=uniform ...] [--imk joint_weight=0.02 ...] [--imk-solver paper] \
        [--smooth HZ|auto] [--use-amp]

Trains the demo's policy (the options of configs/train/xekbc_ibc_demo.json, each ``--set`` changing
one) in-process on a dataset built from the bundled demo, with the demo's steps and batch size,
LeRobot's loader's batches and its two-frame observation window, then rolls out from the episode's
first state.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.cli.demo_options import smoothing_value
from lerobot_xekbc.cli.retarget_cmd import add_imk_arguments, retarget_params
from lerobot_xekbc.datasets import read_info
from lerobot_xekbc.demonstration import DEFAULT_SMOOTHING, DemonstrationOptions
from lerobot_xekbc.policy import XekbcIBCConfig
from lerobot_xekbc.policy.offline_metrics import (
    compare_with_hold,
    correction_gain,
    own_action_rollout,
    step_shares,
    teacher_forced_error,
)
from lerobot_xekbc.policy.training import dataset_tensors, train_in_process
from lerobot_xekbc.policy.with_processors import PolicyWithProcessors
from lerobot_xekbc.resources import bundled_demo, configs_dir
from lerobot_xekbc.retarget.retarget import RetargetParams
from lerobot_xekbc.sim.metrics import FOLLOW_FRACTION, PACE_FACTOR

GOAL_RATIO = 0.5


DEMO = json.loads((configs_dir() / "train" / "xekbc_ibc_demo.json").read_text())


def demo_options() -> dict:
    """The policy options of the main job's schedule (configs/train/xekbc_ibc_demo.json)."""
    return {k: v for k, v in DEMO["policy"].items() if k not in ("type", "device", "push_to_hub")}


def policy_options(train_config: dict) -> dict:
    """The ``xekbc_ibc`` options of a ``lerobot-train`` config (its ``policy`` entry without the
    entries that are not policy options: type, device, push_to_hub)."""
    return {k: v for k, v in train_config["policy"].items() if k not in ("type", "device", "push_to_hub")}


def overrides(pairs: list[str], base: dict | None = None) -> dict:
    """``base`` with ``KEY=VALUE`` pairs as XekbcIBCConfig fields, each converted to the field's type;
    ``counter_examples=TYPE`` picks a proposal and ``counter_examples.fraction=0.3`` (or ``.std``)
    sets its options."""
    defaults = {
        f.name: f.default
        for f in dataclasses.fields(XekbcIBCConfig)
        if not isinstance(f.default, dataclasses._MISSING_TYPE)
    }
    values = dict(base or {})
    for pair in pairs:
        key, _, text = pair.partition("=")
        if key == "counter_examples" or key.startswith("counter_examples."):
            chosen = dict(values.get("counter_examples") or {})
            option = key.partition(".")[2]
            chosen = {"type": text} if not option else chosen | {option: float(text)}
            values["counter_examples"] = chosen
            continue
        if key not in defaults:
            raise SystemExit(f"--set {pair}: unknown xekbc_ibc option '{key}'")
        kind = type(defaults[key]) if defaults[key] is not None else float
        if text.lower() in ("none", "null"):  # an optional option unset (state_noise_fps=none)
            values[key] = None
            continue
        values[key] = (text.lower() in ("1", "true")) if kind is bool else kind(text)
    return values


class SimulatedFollow(NamedTuple):
    """A closed-loop rollout's end-effector path against the reference's."""

    aligned: float  # aligned distance / reference path size
    pace: float  # time to complete the path / the episode's duration
    radius: float  # RMS distance from the path's centre, over the reference's
    length: float  # path length, over the reference's
    follows: bool  # sim.metrics.follows: in order, within FOLLOW_FRACTION, at the pace within PACE_FACTOR


def simulated_follow(policy, root: Path) -> SimulatedFollow:  # noqa: ANN001
    """Closed loop in PyBullet from the episode's first frame, measured against the IMK reference;
    ``policy`` is anything with ``reset()`` and ``select_action`` on the raw joint state (xekbc_ibc,
    or step_regression.py's regressor)."""
    from lerobot_xekbc.sim.controllers import InProcessController

    return simulated_run(root, lambda reference: InProcessController(policy))


def simulated_run(root: Path, controller_for) -> SimulatedFollow:  # noqa: ANN001
    """The controller ``controller_for(reference)`` run in PyBullet from the dataset's first episode's
    first frame for 1.5x its length, measured against its IMK reference."""
    from lerobot_xekbc.kinematics.cards import load_card
    from lerobot_xekbc.sim.metrics import evaluation_steps, path_size, reference_positions, rollout_metrics
    from lerobot_xekbc.sim.reference import load_reference
    from lerobot_xekbc.sim.rollout import run_rollout
    from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

    reference = load_reference(root)
    card = load_card(reference.robot)
    with ArmSimulation(
        card, SimParams(fps=reference.fps)
    ) as sim:  # one PyBullet client per run, closed after
        rollout = run_rollout(
            sim, reference, controller_for(reference), progress=False, steps=evaluation_steps(reference.steps)
        )
    metrics = rollout_metrics(rollout, reference, card.model, tolerance=0.03)
    path = rollout.positions[: metrics["time_to_complete_steps"] + 1]
    target = reference_positions(reference, card.model)

    def length(points: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

    return SimulatedFollow(
        metrics["aligned_distance_normalised"],
        metrics["pace"],
        path_size(path) / path_size(target),
        length(path) / length(target),
        metrics["follows"],
    )


def demo_dataset(
    robot: str,
    out: Path,
    params: RetargetParams | None = None,
    smoothing_hz: float | str | None = DEFAULT_SMOOTHING,
) -> Path:
    """The bundled demo's dataset for one robot under ``out``, retargeted with ``params`` (the
    default trajectory IMK when None) and the given smoothing."""
    build = BuildOptions(
        progress=False,
        params=RetargetParams() if params is None else params,
        demo_options=DemonstrationOptions(smoothing_hz=smoothing_hz or None),
    )
    return build_datasets([bundled_demo()], [robot], out, build).datasets[robot]


def untrained_policy(
    root: Path, repo_id: str, seed: int, options: dict
) -> tuple[PolicyWithProcessors, torch.Tensor, torch.Tensor]:
    """A new xekbc_ibc policy with processors fitted to the dataset (torch seeded with ``seed``
    first), and the dataset's states and actions."""
    from lerobot.utils.feature_utils import dataset_to_policy_features

    info = read_info(root, repo_id)
    meta = info.meta
    states, actions = dataset_tensors(info)
    features = dataset_to_policy_features(meta.features)
    torch.manual_seed(seed)
    config = XekbcIBCConfig(
        input_features={"observation.state": features["observation.state"]},
        output_features={"action": features["action"]},
        device="cpu",
        inference_seed=0,
        **options,
    )
    return PolicyWithProcessors.for_dataset(config, meta), states, actions


class SeedResult(NamedTuple):
    """What one training seed's policy does."""

    ratio: float  # rollout RMSE / hold RMSE, fed its own actions
    seconds: float  # training time
    follow: SimulatedFollow | None  # the closed-loop PyBullet rollout's measures (with --sim)
    one_step: float  # teacher-forced step error / step
    along: float  # median teacher-forced step along the demonstrated one, over its length
    across: float  # median distance of the teacher-forced step off the demonstrated line, over its length
    gain: float  # correction gain


def rollout_ratio(
    root: Path,
    repo_id: str,
    steps: int,
    seed: int,
    options: dict,
    sim: bool = False,
    batch_size: int = 256,
    use_amp: bool = False,
) -> SeedResult:
    """What the policy trained with one seed does."""
    policy, states, actions = untrained_policy(root, repo_id, seed, options)
    start = time.perf_counter()
    train_in_process(policy, states, actions, steps, batch_size=batch_size, seed=seed, use_amp=use_amp)
    seconds = time.perf_counter() - start
    comparison = compare_with_hold(own_action_rollout(policy, states).numpy(), states.numpy())
    one_step = teacher_forced_error(policy, states, actions)
    shares = step_shares(policy, states, actions)
    gain = correction_gain(policy, states)
    follow = simulated_follow(policy, root) if sim else None
    return SeedResult(
        comparison.ratio, seconds, follow, one_step, shares.median_along, shares.median_across, gain
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="nao")
    parser.add_argument("--steps", type=int, default=DEMO["steps"])
    parser.add_argument("--batch-size", type=int, default=DEMO["batch_size"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1000, 1, 2, 3, 4, 5])
    parser.add_argument(
        "--sim", action="store_true", help="also roll each policy out closed loop in PyBullet"
    )
    parser.add_argument(
        "--use-amp",
        action="store_true",
        help="train in bfloat16 autocast, as lerobot-train --policy.use_amp=true does on a CPU",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="xekbc_ibc option over the demo's (repeatable)",
    )
    add_imk_arguments(parser)
    parser.add_argument(
        "--smooth",
        type=smoothing_value,
        default=DEFAULT_SMOOTHING,
        metavar="HZ|auto",
        help=f"low-pass cut-off of the demonstration's keypoints (default {DEFAULT_SMOOTHING})",
    )
    args = parser.parse_args()
    changed = overrides(args.set)
    options = overrides(args.set, demo_options())
    with tempfile.TemporaryDirectory() as tmp:
        root = demo_dataset(args.robot, Path(tmp), retarget_params(args), args.smooth)
        results = [
            rollout_ratio(
                root,
                f"local/xekbc_{args.robot}",
                args.steps,
                seed,
                options,
                args.sim,
                args.batch_size,
                args.use_amp,
            )
            for seed in args.seeds
        ]
    ratios = [r.ratio for r in results]
    print(
        f"{args.robot}, {args.steps} steps of {args.batch_size}, demo options{f' with {changed}' if changed else ''}, smoothing {args.smooth}: rollout / hold = "
        + " / ".join(f"{r:.2f}" for r in ratios)
        + f" (seeds {args.seeds}; median {np.median(ratios):.2f}; goal < {GOAL_RATIO}); "
        f"{np.mean([r.seconds for r in results]):.1f} s training per seed; teacher-forced step error / step "
        + " / ".join(f"{r.one_step:.2f}" for r in results)
        + "; teacher-forced step along / across the demonstrated one (medians) "
        + " / ".join(f"{r.along:.2f}, {r.across:.2f}" for r in results)
        + "; correction gain (share of a 0.03 rad offset undone in one step) "
        + " / ".join(f"{r.gain:.3f}" for r in results)
    )
    if args.sim:
        follows = [r.follow for r in results]
        aligned = [f.aligned for f in follows]
        print(
            f"{args.robot}, closed loop in PyBullet: aligned distance / path size = "
            + " / ".join(f"{a:.2f}" for a in aligned)
            + f" (median {np.median(aligned):.2f}); pace (time to complete / the episode's) "
            + " / ".join(f"{f.pace:.2f}" for f in follows)
            + f"; follows (<= {FOLLOW_FRACTION}, pace within {PACE_FACTOR}x): {sum(f.follows for f in follows)} of {len(follows)}; "
            "RMS radius / reference's "
            + " / ".join(f"{f.radius:.2f}" for f in follows)
            + "; path length / reference's "
            + " / ".join(f"{f.length:.2f}" for f in follows)
        )


if __name__ == "__main__":
    main()
