"""Two demonstrations that leave one pose in opposite directions: which policies commit to one?

The same circle drawn counter-clockwise and clockwise from its top (``make-demo --motion circle`` and
``circle_cw``, the same demonstrator and noise; half a lap each by default, so that the two ways
leave the top pose and meet again only at the bottom, as around an obstacle) make one dataset of
two episodes that start from the same pose at rest. From that pose a regression of the
step sees two answers and averages them; an energy over (s, a) can hold both and pick one. With
``--laps 1`` (and ``--frames 150``) the two ways also pass the bottom pose at the same time,
0.002 rad apart and in opposite directions: a second fork halfway along. Each policy is rolled
out in PyBullet from episode 0's first state for 1.5x the episode's length and measured against
both references (``sim.metrics.follows``: in order within a quarter of the path size, at the pace
within 1.5x); it "completes a path" when it follows one of them. Beside it, each ``xekbc_ibc``
policy's teacher-forced step on the demonstrated windows of both episodes, along and across the
demonstrated step (``offline_metrics.step_shares``): short picks make a rollout lag, picks off the
line cut. Run:

    .venv/bin/python benchmarks/multimodal_task.py [--robot nao] [--seeds 1000 1 2 3 4] [--act] \
        [--laps 0.5] [--frames 75] [--steps 1200] [--batch-size 150] [--energies mlp quadratic wells] \
        [--mlp KEY=VALUE ...] [--quadratic KEY=VALUE ...] [--wells KEY=VALUE ...] \
        [--mlp-config CONFIG.json] [--use-amp] [--search-sizes 1024x6 4096x10]

``xekbc_ibc`` is trained in-process as ``lerobot-train`` would (``policy.training``), on the demo's
network and batch size for ``--steps``, with the MLP energy of the paper configurations over the
paper's state (three quarters of the counter-examples around its minimum, the search started
uniformly, no clock; ``--mlp counter_examples=uniform`` for uniform ones), with the demo's quadratic
energy, and with two quadratic wells per state (``energy=wells``, each step the
centre of the previous step's well); ``--act`` also trains
LeRobot's ACT with ``lerobot-train`` (configs/train/act_demo.json, seed 1000) and rolls it out the
same way.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.datasets import PREVIOUS_STATE, read_frames, read_info
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.resources import configs_dir
from lerobot_xekbc.skeleton import write_openpose_folder

sys.path.insert(0, str(Path(__file__).parent))
from policy_rollout import demo_options, overrides, policy_options, untrained_policy  # noqa: E402

MOTIONS = ("circle", "circle_cw")
# The paper configurations' MLP energy (configs/train/xekbc_ibc_ROBOT.json: three quarters of the
# counter-examples around its minimum, the search started uniformly, 3 rounds) over the paper's state
# (no clock), on the demo's network and batch size.
MLP = [
    "energy=mlp",
    "counter_examples=model",
    "counter_examples.fraction=0.75",
    "counter_examples.std=0.15",
    "inference_iterations=3",
    "inference_start=uniform",
    "clock_input=false",
]
QUADRATIC: list[str] = []  # the demo's options as they are
# The demo's options with two quadratic wells per state, each step the centre of the previous step's well.
WELLS = ["energy=wells", "energy_modes=2", "inference=minimum", "inference_start=previous_step"]


def two_way_dataset(robot: str, out: Path, frames: int, fps: float, laps: float = 1.0) -> Path:
    """One dataset of ``robot`` with the circle counter-clockwise (episode 0) and clockwise (1)."""
    folders = []
    for motion in MOTIONS:
        demo = synthesize_demo(motion, frames, fps, laps=laps, seed=0)
        folder = out / "captures" / motion
        write_openpose_folder(demo.sequence, folder, prefix=motion, units="mm")
        folders.append(folder)
    options = BuildOptions(progress=False, environment_state=True)
    return build_datasets(folders, [robot], out / "datasets", options).datasets[robot]


def episode_tensors(root: Path) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Every frame's q_t, q_(t-1) (the dataset's column: the episodes kept apart) and action."""
    frames = read_frames(read_info(root), ("observation.state", PREVIOUS_STATE, "action"))
    as_tensor = lambda key: torch.as_tensor(frames[key]).float()  # noqa: E731
    return as_tensor("observation.state"), as_tensor(PREVIOUS_STATE), as_tensor("action")


def which_path(controller, root: Path) -> tuple[list[dict], np.ndarray]:  # noqa: ANN001
    """Roll ``controller`` out from episode 0's first state; its measures against each episode."""
    from lerobot_xekbc.kinematics.cards import load_card
    from lerobot_xekbc.sim.metrics import evaluation_steps, following, reference_positions
    from lerobot_xekbc.sim.reference import load_reference
    from lerobot_xekbc.sim.rollout import run_rollout
    from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

    references = [load_reference(root, episode) for episode in range(len(MOTIONS))]
    card = load_card(references[0].robot)
    with ArmSimulation(card, SimParams(fps=references[0].fps)) as sim:
        rollout = run_rollout(
            sim, references[0], controller, progress=False, steps=evaluation_steps(references[0].steps)
        )
    measures = []
    for reference in references:
        path = reference_positions(reference, card.model)
        track = following(rollout.positions, path, reference.steps)
        measures.append({"aligned": track.aligned, "pace": track.pace, "follows": track.follows})
    return measures, rollout.positions


def verdict(measures: list[dict]) -> str:
    """Which demonstrated path the rollout completed."""
    done = [motion for motion, m in zip(MOTIONS, measures, strict=True) if m["follows"]]
    return " and ".join(done) if done else "neither"


class Schedule(NamedTuple):
    """What one energy is trained with: its options over the demo's, steps and batch size."""

    options: dict
    steps: int
    batch_size: int


def paper_schedule(config: Path, settings: list[str]) -> Schedule:
    """The policy options, steps and batch size of a ``lerobot-train`` config (the paper's per-robot
    configs/train/xekbc_ibc_ROBOT.json), with ``settings`` over them."""
    train = json.loads(config.read_text())
    return Schedule(overrides(settings, policy_options(train)), int(train["steps"]), int(train["batch_size"]))


def in_process(  # noqa: ANN201
    root: Path,
    robot: str,
    frames: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
    schedule: Schedule,
    seed: int,
    use_amp: bool,
    timestamps: torch.Tensor,
):
    """An ``xekbc_ibc`` policy trained in this process on ``frames`` (``episode_tensors(root)``, each
    frame's time in its episode ``timestamps``) as ``schedule`` says (in bfloat16 autocast with
    ``use_amp``, as ``--policy.use_amp=true``)."""
    from lerobot_xekbc.policy.training import train_in_process

    policy, _, _ = untrained_policy(root, f"local/xekbc_{robot}", seed, schedule.options)
    states, previous, actions = frames
    train_in_process(
        policy,
        states,
        actions,
        schedule.steps,
        schedule.batch_size,
        seed,
        previous=previous,
        use_amp=use_amp,
        timestamps=timestamps if policy.config.clock_input else None,
    )
    return policy


def act_checkpoint(root: Path, robot: str, out: Path) -> Path:
    """LeRobot's ACT trained by ``lerobot-train`` with configs/train/act_demo.json on ``root``."""
    trainer = Path(sys.executable).with_name("lerobot-train")
    command = [
        str(trainer),
        f"--config_path={configs_dir() / 'train' / 'act_demo.json'}",
        f"--dataset.repo_id=local/xekbc_{robot}",
        f"--dataset.root={root}",
        f"--output_dir={out}",
    ]
    result = subprocess.run(
        command, capture_output=True, text=True, env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"}
    )
    if result.returncode != 0:
        raise SystemExit(f"lerobot-train (ACT) failed:\n{result.stderr[-2000:]}")
    return out / "checkpoints" / "last" / "pretrained_model"


def search_size(text: str) -> tuple[int, int]:
    """``SAMPLESxROUNDS`` as (samples, rounds)."""
    samples, _, rounds = text.partition("x")
    if not (samples.isdigit() and rounds.isdigit()):
        raise argparse.ArgumentTypeError(f"expected SAMPLESxROUNDS such as 1024x6, got '{text}'")
    return int(samples), int(rounds)


def report(name: str, seed: int | str, measures: list[dict], seconds: float) -> str:
    figures = "; ".join(
        f"{motion} {m['aligned']:.2f} at pace {m['pace']:.2f}"
        for motion, m in zip(MOTIONS, measures, strict=True)
    )
    return f"{name:<10} seed {seed}: completes {verdict(measures):<9} ({figures}; trained in {seconds:.0f} s)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="nao")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1000, 1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--batch-size", type=int, default=150)
    parser.add_argument("--frames", type=int, default=75, help="frames per demonstration")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument(
        "--laps",
        type=float,
        default=0.5,
        help="laps per demonstration: 0.5 leaves the top both ways and meets at the bottom (one fork), "
        "1 also crosses there halfway (two forks)",
    )
    parser.add_argument(
        "--mlp", action="append", default=[], metavar="KEY=VALUE", help="an option of the MLP energy"
    )
    parser.add_argument(
        "--mlp-config",
        type=Path,
        help="train the MLP energy with this lerobot-train config's policy options, steps and batch "
        "size (e.g. configs/train/xekbc_ibc_nao.json) instead of the demo's",
    )
    parser.add_argument("--use-amp", action="store_true", help="train xekbc_ibc in bfloat16 autocast")
    parser.add_argument(
        "--wells", action="append", default=[], metavar="KEY=VALUE", help="an option of the wells energy"
    )
    parser.add_argument(
        "--quadratic",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an option of the quadratic energy over the demo's",
    )
    parser.add_argument(
        "--energies", nargs="+", choices=("mlp", "quadratic", "wells"), default=["mlp", "quadratic", "wells"]
    )
    parser.add_argument("--act", action="store_true", help="also train and roll out LeRobot's ACT")
    parser.add_argument(
        "--search-sizes",
        type=search_size,
        nargs="*",
        default=[],
        metavar="SAMPLESxROUNDS",
        help="also measure each trained policy's teacher-forced step with these inference searches "
        "(e.g. 1024x6 4096x10): whether a wider search finds a better minimum of the same energy",
    )
    parser.add_argument("--keep", type=Path, help="keep the datasets and checkpoints in this folder")
    args = parser.parse_args()
    from lerobot_xekbc.datasets import read_info
    from lerobot_xekbc.policy.offline_metrics import step_shares
    from lerobot_xekbc.policy.training import frame_timestamps
    from lerobot_xekbc.sim.controllers import InProcessController, PolicyController

    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        root = two_way_dataset(args.robot, work, args.frames, args.fps, args.laps)
        print(f"{args.robot}: {root} (episode 0 {MOTIONS[0]}, episode 1 {MOTIONS[1]})", flush=True)
        counts: dict[str, list[str]] = {}
        demo = lambda settings: Schedule(  # noqa: E731
            overrides(settings, demo_options()), args.steps, args.batch_size
        )
        schedules = {
            "mlp": paper_schedule(args.mlp_config, args.mlp) if args.mlp_config else demo(MLP + args.mlp),
            "quadratic": demo(QUADRATIC + args.quadratic),
            "wells": demo(WELLS + args.wells),
        }
        frames = episode_tensors(root)
        states, previous, actions = frames
        timestamps = frame_timestamps(read_info(root, f"local/xekbc_{args.robot}"))
        for name in args.energies:
            for seed in args.seeds:
                start = time.perf_counter()
                policy = in_process(root, args.robot, frames, schedules[name], seed, args.use_amp, timestamps)
                seconds = time.perf_counter() - start
                shares = step_shares(policy, states, actions, previous, timestamps=timestamps)
                measures, _ = which_path(InProcessController(policy), root)
                counts.setdefault(name, []).append(verdict(measures))
                print(report(name, seed, measures, seconds), flush=True)
                print(
                    f"{'':<10} teacher-forced step over the demonstrated one (median): along "
                    f"{shares.median_along:.2f}, across {shares.median_across:.2f}",
                    flush=True,
                )
                for samples, rounds in args.search_sizes:
                    config = policy.config
                    kept = config.inference_samples, config.inference_iterations
                    config.inference_samples, config.inference_iterations = samples, rounds
                    try:
                        wider = step_shares(policy, states, actions, previous, timestamps=timestamps)
                    finally:
                        config.inference_samples, config.inference_iterations = kept
                    print(
                        f"{'':<10} the same searched with {samples} candidates x {rounds} rounds: along "
                        f"{wider.median_along:.2f}, across {wider.median_across:.2f}",
                        flush=True,
                    )
        if args.act:
            start = time.perf_counter()
            checkpoint = act_checkpoint(root, args.robot, work / "act")
            measures, _ = which_path(PolicyController(checkpoint), root)
            counts["act"] = [verdict(measures)]
            print(report("act", 1000, measures, time.perf_counter() - start), flush=True)
    for name, verdicts in counts.items():
        completed = sum(v != "neither" for v in verdicts)
        print(
            f"{name}: completes one of the two paths in {completed} of {len(verdicts)} ({', '.join(verdicts)})"
        )


if __name__ == "__main__":
    main()
