"""A Rerun recording of the embodiment gap: the demonstrator and the robots moving, with their
energy curves (full model and each ablation) on the same timeline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun.blueprint as rrb

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.demonstration.recording import log_demonstration
from lerobot_xekbc.embodiment.config import ABLATIONS
from lerobot_xekbc.embodiment.evaluate import GapEvaluation
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.retarget.recording import ROBOT_SPACING_M, log_result, scene_views
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.viz.palette import series_color
from lerobot_xekbc.viz.recording import open_recording, send_series


def gap_blueprint(scenes: list[rrb.Spatial3DView], ablations: tuple[str, ...] = ABLATIONS) -> rrb.Blueprint:
    """The embodiments' 3D views on top, the full model's energy below them, the ablations in a row at
    the bottom."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Grid(*scenes),
            rrb.TimeSeriesView(name="energy (full model)", origin="plots/energy/full"),
            rrb.Horizontal(
                *[
                    rrb.TimeSeriesView(name=a.replace("_", " "), origin=f"plots/energy/{a}")
                    for a in ablations[1:]
                ]
            ),
            row_shares=[3, 2, 2],
        ),
        collapse_panels=True,
    )


def record_gap(
    demo: Demonstration,
    results: list[RetargetResult],
    evaluation: GapEvaluation,
    path: str | Path,
    cards: dict[str, RobotCard] | None = None,
) -> Path:
    """Skeleton and robots (following q_IMK) as in the retargeting recording, plus
    ``plots/energy/<ablation>/<embodiment>/<method>`` for the traces of this demo."""
    path = Path(path)
    rec = open_recording(path, recording_name=f"embodiment gap {Path(demo.path).name}")
    rec.send_blueprint(gap_blueprint(scene_views(demo, results, cards)))
    log_demonstration(rec, demo)
    shoulder = demo.sequence.keypoints[0, 2, :3]
    for i, result in enumerate(results):
        log_result(
            rec,
            result,
            np.array([shoulder[0], shoulder[1] - ROBOT_SPACING_M * (i + 1), 0.0]),
            (cards or {}).get(result.robot),
        )
    for trace in evaluation.traces:
        if trace.demo != demo.path:
            continue
        for ablation, energy in trace.energy.items():
            send_series(
                rec,
                f"plots/energy/{ablation}/{trace.embodiment}/{trace.method}",
                energy,
                trace.fps,
                series_color(trace.embodiment, trace.method),
                trace.embodiment
                if trace.embodiment == trace.method
                else f"{trace.embodiment} {trace.method.upper()}",
            )
    rec.flush()
    rec.disconnect()
    return path
