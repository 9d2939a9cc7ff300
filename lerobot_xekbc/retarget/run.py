"""Retarget one demonstration to several robots and write results, metrics, figures, recording.

Both of the demonstrator's arms (``retarget_arms``) are the same run once per arm, each into its
own folder (``out/left``, ``out/right``), all moved into place together.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.outputs import OutputSet, first_collision, safe_child
from lerobot_xekbc.retarget.figures import plot_joint_angles, plot_trajectories
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.retarget.retarget import RetargetParams, retarget


@dataclass(frozen=True)
class RetargetRun:
    """The results of one run and the files written for it."""

    results: list[RetargetResult]
    metrics_path: Path
    figures: list[Path]
    recording: Path | None

    @property
    def paths(self) -> list[Path]:
        """Every file written but the results: metrics, figures, recording."""
        return [self.metrics_path, *self.figures, *([self.recording] if self.recording else [])]


def _cards(robots: list[str]) -> dict[str, RobotCard]:
    """The robots' cards by name; two robots that are one card are refused."""
    loaded = [(str(robot), load_card(robot)) for robot in robots]
    collision = first_collision((spec, card.name) for spec, card in loaded)
    if collision:
        raise XekbcError(
            f"robots '{collision[0]}' and '{collision[1]}' are both the robot card '{collision[2]}'; "
            "give each robot once"
        )
    return {card.name: card for _, card in loaded}


def _run(
    demo: Demonstration,
    cards: dict[str, RobotCard],
    out: Path,
    params: RetargetParams,
    record: bool,
    progress: bool,
) -> tuple[RetargetRun, dict]:
    """Retarget ``demo`` to every card: the run (paths inside ``out``) and its metrics."""
    for name in cards:
        safe_child(out, name, "robot card name", parts=1, suffix=".npz")
    results = [retarget(demo, card, params, progress=progress) for card in cards.values()]
    metrics = {
        "demo": demo.path,
        "arm": demo.arm,
        "frames": demo.motion.num_frames,
        "fps": demo.motion.fps,
        "params": params.to_dict(),
        "robots": {r.robot: {"scale": r.scale, **r.metrics()} for r in results},
    }
    figures = [out / "ee_trajectories.png", out / "joint_angles.png"]
    return RetargetRun(
        results, out / "metrics.json", figures, out / "retargeting.rrd" if record else None
    ), metrics


def _stage(
    staged: OutputSet, demo: Demonstration, run: RetargetRun, metrics: dict, cards: dict[str, RobotCard]
) -> None:
    """Write one run's results, metrics, figures and recording into the staging set."""
    out = run.metrics_path.parent
    for result in run.results:
        result.save(staged.stage(safe_child(out, result.robot, "robot card name", parts=1, suffix=".npz")))
    staged.stage(run.metrics_path).write_text(json.dumps(metrics, indent=2))
    plot_trajectories(run.results, staged.stage(run.figures[0]))
    plot_joint_angles(run.results, staged.stage(run.figures[1]))
    if run.recording is not None:
        from lerobot_xekbc.retarget.recording import record_retargeting

        record_retargeting(demo, run.results, staged.stage(run.recording), cards)


def retarget_all(
    demo: Demonstration,
    robots: list[str],
    out: Path,
    params: RetargetParams = RetargetParams(),
    record: bool = True,
    progress: bool = True,
) -> RetargetRun:
    """Retarget ``demo`` to every robot; write ``<robot>.npz``, ``metrics.json``, the figures and
    ``retargeting.rrd`` into ``out``, all moved into place together once complete."""
    cards = _cards(robots)
    run, metrics = _run(demo, cards, out, params, record, progress)
    with OutputSet() as staged:
        _stage(staged, demo, run, metrics, cards)
    return run


def retarget_arms(
    demos: dict[str, Demonstration],
    robots: list[str],
    out: Path,
    params: RetargetParams = RetargetParams(),
    record: bool = True,
    progress: bool = True,
) -> dict[str, RetargetRun]:
    """Retarget each arm's demonstration to every robot, each arm's outputs in ``out/<arm>`` (as
    :func:`retarget_all` writes them), all moved into place together once every arm is done."""
    cards = _cards(robots)
    runs = {arm: _run(demo, cards, out / arm, params, record, progress) for arm, demo in demos.items()}
    with OutputSet() as staged:
        for arm, (run, metrics) in runs.items():
            _stage(staged, demos[arm], run, metrics, cards)
    return {arm: run for arm, (run, _) in runs.items()}


def metrics_table(results: list[RetargetResult]) -> str:
    """A markdown table of the headline metrics per robot and method."""
    lines = [
        "| robot | method | shape error | joint error (rad) | position RMSE (m) | limit violations | unconverged frames | ms/frame |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for result in results:
        for method, m in result.metrics().items():
            lines.append(
                f"| {result.robot} | {method} | {m['shape_error']:.3f} | {m['joint_error']:.3f} | {m['position_rmse_m']:.3f} "
                f"| {m['limit_violations']} | {m['unconverged_frames']} | {m['ms_per_frame']:.2f} |"
            )
    return "\n".join(lines)
