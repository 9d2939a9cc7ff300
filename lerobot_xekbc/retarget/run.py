"""Retarget one demonstration to several robots and write results, metrics, figures, recording."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.kinematics.cards import load_card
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
    ``retargeting.rrd`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    cards = {card.name: card for card in (load_card(robot) for robot in robots)}
    results = [retarget(demo, card, params, progress=progress) for card in cards.values()]
    for result in results:
        result.save(out / f"{result.robot}.npz")
    metrics = {
        "demo": demo.path,
        "frames": demo.motion.num_frames,
        "fps": demo.motion.fps,
        "params": params.to_dict(),
        "robots": {r.robot: {"scale": r.scale, **r.metrics()} for r in results},
    }
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2))
    figures = [plot_trajectories(results, out / "ee_trajectories.png"), plot_joint_angles(results, out / "joint_angles.png")]
    recording = None
    if record:
        from lerobot_xekbc.viz.retargeting import record_retargeting

        recording = record_retargeting(demo, results, out / "retargeting.rrd", cards)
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
