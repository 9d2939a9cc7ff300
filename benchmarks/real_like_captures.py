"""Captures made to look like real ones, through the whole pipeline: does each robot's policy follow?

Three right-arm captures unlike the bundled demo: short and fast (a figure eight of 99 frames at
30 fps), long (a circle of 1,247 frames at 50 fps, six laps) and at a low rate (a line of 400
frames at 25 fps), each with centimetre keypoint noise and runs of missing keypoints, written in
millimetres as OpenPose 3D folders (which carry no frame rate: they are read at the reader's 30 fps,
as a user's folder is without ``--fps``; ``--read-fps nominal`` reads each at its own rate, as
``--fps`` does, and ``--read-fps N`` all at N). ``--capture-fps N`` samples each capture's motion at
N fps over its own duration (as a motion-capture system at N Hz would record it; the same noise on
every frame) and reads it at N. Each becomes one dataset per robot (executable references:
limits, speed, no self-collision, no floor), whose own actions are replayed in PyBullet; a policy is
then trained on it with a training template's options and its epochs turned into steps for the
capture's length (``xekbc train-config``'s rule), rolled out closed loop and measured against the
reference as ``xekbc sim-eval`` does (``sim.metrics.follows``). Run:

    .venv/bin/python benchmarks/real_like_captures.py [--robots nao amir mh5 lbr] \\
        [--captures short_fast long low_rate] [--template demo | --paper] [--seeds 1000] [--use-amp] \\
        [--epochs N] [--set energy=mlp --set counter_examples=uniform ...] [--smooth HZ|auto] \\
        [--velocity-frames K|auto] [--read-fps nominal|N | --capture-fps N]

``--template demo`` (the default) is the main job's policy (configs/train/xekbc_ibc_demo.json, 300
epochs); ``--paper`` trains each robot with its own paper configuration
(configs/train/xekbc_ibc_ROBOT.json: the MLP energy and the paper's epochs).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import torch

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.cli.build_dataset_cmd import (
    DATASET_SMOOTHING,
    DATASET_VELOCITY_FRAMES,
    dataset_retarget_params,
    velocity_frames_value,
)
from lerobot_xekbc.cli.demo_options import smoothing_value
from lerobot_xekbc.demonstration import DemonstrationOptions
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.policy.schedule import training_config
from lerobot_xekbc.policy.training import train_in_process
from lerobot_xekbc.skeleton import write_openpose_folder

sys.path.insert(0, str(Path(__file__).parent))
from policy_rollout import (  # noqa: E402
    overrides,
    policy_options,
    simulated_follow,
    simulated_run,
    untrained_policy,
)


class Capture(NamedTuple):
    """One synthesised capture: ``synthesize_demo``'s arguments."""

    motion: str
    frames: int
    fps: float
    laps: float
    jitter_m: float
    dropped: int
    seed: int


CAPTURES = {
    "short_fast": Capture("figure8", 99, 30.0, 1.5, 0.015, 6, 11),
    "long": Capture("circle", 1247, 50.0, 6.0, 0.012, 24, 12),
    "low_rate": Capture("line", 400, 25.0, 3.0, 0.02, 10, 13),
}
PAPER_ROBOTS = ("nao", "amir", "mh5", "lbr")


def sampled_at(capture: Capture, fps: float | None) -> Capture:
    """``capture``'s motion sampled at ``fps`` over the same duration (itself if None)."""
    if not fps:
        return capture
    return capture._replace(frames=round(capture.frames * fps / capture.fps), fps=fps)


class Outcome(NamedTuple):
    """A robot's replay and policy on one capture (aligned distance / path size, pace, follows)."""

    frames: int
    replay: tuple[float, float, bool]
    policy: tuple[float, float, bool]
    steps: int
    seconds: float


def capture_datasets(
    name: str,
    robots: list[str],
    out: Path,
    smoothing_hz: float | str | None = DATASET_SMOOTHING,
    velocity_frames: int | str = DATASET_VELOCITY_FRAMES,
    read_fps: float | None = None,
    capture_fps: float | None = None,
) -> dict[str, Path]:
    """``CAPTURES[name]`` written as an OpenPose 3D folder in millimetres and built for ``robots``
    (read at ``read_fps``, the reader's default if None; keypoints low-pass filtered at
    ``smoothing_hz``, the previous-state column ``velocity_frames`` back); with ``capture_fps``, its
    motion sampled at that rate over the same duration and read at it."""
    capture = sampled_at(CAPTURES[name], capture_fps)
    read_fps = capture_fps or read_fps
    demo = synthesize_demo(
        capture.motion,
        capture.frames,
        capture.fps,
        laps=capture.laps,
        jitter_m=capture.jitter_m,
        dropped=capture.dropped,
        seed=capture.seed,
    )
    folder = out / "captures" / name
    write_openpose_folder(demo.sequence, folder, prefix=name, units="mm")
    report = build_datasets(
        [folder],
        robots,
        out / "datasets" / name,
        BuildOptions(
            progress=False,
            demo_options=DemonstrationOptions(
                smoothing_hz=smoothing_hz, reader_options={"fps": read_fps} if read_fps else {}
            ),
            velocity_frames=velocity_frames,
            params=dataset_retarget_params(),
        ),
    )
    missing = set(robots) - set(report.datasets)
    if missing:
        raise SystemExit(f"{name}: no dataset for {sorted(missing)}: {report.skipped}")
    return report.datasets


def replayed(root: Path) -> tuple[float, float, bool]:
    """The episode's own actions, open loop in PyBullet, measured against its reference."""
    from lerobot_xekbc.sim.controllers import ReplayController

    replay = simulated_run(root, ReplayController)
    return replay.aligned, replay.pace, bool(replay.follows)


def trained_follow(
    root: Path,
    robot: str,
    template: str,
    seed: int,
    use_amp: bool,
    epochs: int | None = None,
    settings: list[str] | None = None,
) -> tuple[tuple[float, float, bool], int, float]:
    """A policy trained in-process on ``root`` with ``template``'s options (``settings`` over them)
    and epochs (``epochs`` if given), as steps for this dataset's length, and its closed-loop measures."""
    from lerobot_xekbc.datasets import read_info

    info = read_info(root, f"local/xekbc_{robot}")
    config, schedule = training_config(
        template, info.repo_id, root, info.meta.total_frames, epochs, velocity_frames=info.velocity_frames
    )
    options = overrides(settings or [], policy_options(config))
    policy, states, actions = untrained_policy(root, f"local/xekbc_{robot}", seed, options)
    start = time.perf_counter()
    train_in_process(policy, states, actions, schedule.steps, schedule.batch_size, seed, use_amp=use_amp)
    seconds = time.perf_counter() - start
    follow = simulated_follow(policy, root)
    return (follow.aligned, follow.pace, bool(follow.follows)), schedule.steps, seconds


def cell(measure: tuple[float, float, bool]) -> str:
    aligned, pace, follows = measure
    return f"{aligned:.2f}, {pace:.2f} ({'follows' if follows else 'does not'})"


NOMINAL = "nominal"


def read_fps_value(text: str) -> float | str:
    """``--read-fps``' value: ``nominal`` or a positive rate."""
    if text == NOMINAL:
        return NOMINAL
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"a positive rate or {NOMINAL}, not {text!r}")
    return value


def main() -> None:
    from lerobot_xekbc.datasets import read_info

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=list(PAPER_ROBOTS))
    parser.add_argument("--captures", nargs="+", choices=tuple(CAPTURES), default=list(CAPTURES))
    choice = parser.add_mutually_exclusive_group()
    choice.add_argument(
        "--template", default="demo", help="training template (default: demo, the main job's)"
    )
    choice.add_argument("--paper", action="store_true", help="each robot's own paper configuration")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1000])
    parser.add_argument("--epochs", type=int, help="epochs instead of the template's")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="a policy option over the template's"
    )
    parser.add_argument("--use-amp", action="store_true", help="train in bfloat16 autocast")
    parser.add_argument(
        "--smooth",
        type=smoothing_value,
        default=DATASET_SMOOTHING,
        help=f"keypoint low-pass cut-off in Hz, as `xekbc build-dataset --smooth` (default {DATASET_SMOOTHING})",
    )
    parser.add_argument(
        "--velocity-frames",
        type=velocity_frames_value,
        default=DATASET_VELOCITY_FRAMES,
        metavar="K|auto",
        help="build with `xekbc build-dataset --velocity-frames K|auto`: the policy's velocity over K frames "
        f"(default {DATASET_VELOCITY_FRAMES}, as build-dataset's)",
    )
    rate = parser.add_mutually_exclusive_group()
    rate.add_argument(
        "--read-fps",
        type=read_fps_value,
        help="read the captures at their own rates (nominal) or all at N fps (default: the reader's 30)",
    )
    rate.add_argument(
        "--capture-fps", type=float, help="sample every capture's motion at N fps over its duration"
    )
    parser.add_argument("--keep", type=Path, help="keep the captures and datasets in this folder")
    args = parser.parse_args()
    if args.paper and set(args.robots) - set(PAPER_ROBOTS):
        raise SystemExit(f"--paper has configurations for {', '.join(PAPER_ROBOTS)} only")
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; policies: "
        f"{'each robot’s paper configuration' if args.paper else f'template {args.template}'}"
    )
    print(
        "| capture | frames | robot | replay: aligned, pace | seed | steps | policy: aligned, pace | training s |"
    )
    print("|---|---:|---|---|---:|---:|---|---:|")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        for name in args.captures:
            read_fps = CAPTURES[name].fps if args.read_fps == NOMINAL else args.read_fps
            datasets = capture_datasets(
                name, args.robots, work, args.smooth or None, args.velocity_frames, read_fps, args.capture_fps
            )
            frames = sampled_at(CAPTURES[name], args.capture_fps).frames
            info = read_info(next(iter(datasets.values())))
            print(f"<!-- {name}: {info.fps:g} fps, velocity over {info.velocity_frames} frames -->")
            for robot in args.robots:
                replay = replayed(datasets[robot])
                for seed in args.seeds:
                    template = robot if args.paper else args.template
                    policy, steps, seconds = trained_follow(
                        datasets[robot], robot, template, seed, args.use_amp, args.epochs, args.set
                    )
                    rows.append((replay[2], policy[2]))
                    print(
                        f"| {name} | {frames} | {robot} | {cell(replay)} | {seed} | {steps} | "
                        f"{cell(policy)} | {seconds:.0f} |",
                        flush=True,
                    )
    replays = [policy for replay, policy in rows if replay]
    print(
        f"policies that follow where the reference replays: {sum(replays)} of {len(replays)} "
        f"({sum(not replay for replay, _ in rows)} runs whose replay does not follow left out)"
    )


if __name__ == "__main__":
    main()
