"""Retarget one demonstration to several robots and write results, metrics, figures, recording."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import load_card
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
    loaded = [(str(robot), load_card(robot)) for robot in robots]
    collision = first_collision((spec, card.name) for spec, card in loaded)
    if collision:
        raise XekbcError(
            f"robots '{collision[0]}' and '{collision[1]}' are both the robot card '{collision[2]}'; "
            "give each robot once"
        )
    cards = {card.name: card for _, card in loaded}
    npz = {name: safe_child(out, name, "robot card name", parts=1, suffix=".npz") for name in cards}
    results = [retarget(demo, card, params, progress=progress) for card in cards.values()]
    metrics = {
        "demo": demo.path,
        "frames": demo.motion.num_frames,
        "fps": demo.motion.fps,
        "params": params.to_dict(),
        "robots": {r.robot: {"scale": r.scale, **r.metrics()} for r in results},
    }
    metrics_path, figures = out / "metrics.json", [out / "ee_trajectories.png", out / "joint_angles.png"]
    recording = out / "retargeting.rrd" if record else None
    with OutputSet() as staged:
        for result in results:
            result.save(staged.stage(npz[result.robot]))
        staged.stage(metrics_path).write_text(json.dumps(metrics, indent=2))
        plot_trajectories(results, staged.stage(figures[0]))
        plot_joint_angles(results, staged.stage(figures[1]))
        if recording is not None:
            from lerobot_xekbc.retarget.recording import record_retargeting

            record_retargeting(demo, results, staged.stage(recording), cards)
    return RetargetRun(results, metrics_path, figures, recording)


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
