"""A Rerun recording of a rollout: the robot from its URDF, reference and rollout trails, errors, energy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.outputs import write_with
from lerobot_xekbc.sim.rollout import Rollout
from lerobot_xekbc.viz.palette import method_color
from lerobot_xekbc.viz.recording import open_recording, send_series, set_frame
from lerobot_xekbc.viz.robot import RobotDrawing
from lerobot_xekbc.viz.skeleton import log_trail
from lerobot_xekbc.viz.views import facing, framed_view

REFERENCE_COLOR = method_color("reference")
ROLLOUT_COLOR = method_color("rollout")


def sim_blueprint(scene: rrb.Spatial3DView, with_energy: bool) -> rrb.Blueprint:
    """The 3D scene on top; the end-effector error and the energy (reference and rollout) below."""
    plots = [rrb.TimeSeriesView(name="end-effector error (m)", origin="plots/ee_error_m")]
    if with_energy:
        plots.append(rrb.TimeSeriesView(name="embodiment energy", origin="plots/energy"))
    return rrb.Blueprint(rrb.Vertical(scene, rrb.Horizontal(*plots), row_shares=[3, 2]), collapse_panels=True)


def scene_view(drawing: RobotDrawing, rollout: Rollout, reference_path: np.ndarray) -> rrb.Spatial3DView:
    """The robot's 3D view, framed on where its arm went and on both end-effector paths, facing the
    reference path."""
    points = np.concatenate((drawing.motion_points(rollout.q), rollout.positions, reference_path))
    return framed_view("rollout", "world", points, facing(reference_path, base=np.zeros(3)))


def _write(
    path: Path,
    model: RobotModel,
    rollout: Rollout,
    reference_path: np.ndarray,
    energy: np.ndarray | None,
    reference_energy: np.ndarray | None,
) -> None:
    rec = open_recording(path, recording_name=f"sim-eval {model.name}")
    drawing = RobotDrawing(model, "world/robot")
    rec.send_blueprint(sim_blueprint(scene_view(drawing, rollout, reference_path), energy is not None))
    drawing.log_geometry(rec)
    log_trail(rec, "world/reference_trail", reference_path, REFERENCE_COLOR)
    log_trail(rec, "world/rollout_trail", rollout.positions, ROLLOUT_COLOR)
    # The rollout may run past the episode (sim.metrics.evaluation_steps): the reference then holds its end.
    reference_at = reference_path[np.minimum(np.arange(len(rollout.q)), len(reference_path) - 1)]
    for frame, q in enumerate(rollout.q):
        set_frame(rec, frame, rollout.fps)
        drawing.log_pose(rec, q)
        rec.log(
            "world/rollout_tip", rr.Points3D([rollout.positions[frame]], colors=[ROLLOUT_COLOR], radii=0.01)
        )
        rec.log(
            "world/reference_tip", rr.Points3D([reference_at[frame]], colors=[REFERENCE_COLOR], radii=0.008)
        )
    error = np.linalg.norm(rollout.positions - reference_at, axis=1)
    send_series(rec, "plots/ee_error_m", error, rollout.fps, ROLLOUT_COLOR, "rollout - reference")
    if energy is not None:
        send_series(
            rec, "plots/energy/rollout", np.asarray(energy, float), rollout.fps, ROLLOUT_COLOR, "rollout"
        )
    if reference_energy is not None:
        send_series(
            rec,
            "plots/energy/reference",
            np.asarray(reference_energy, float),
            rollout.fps,
            REFERENCE_COLOR,
            "reference (IMK)",
        )
    rec.flush()
    rec.disconnect()


def record_rollout(
    path: str | Path,
    model: RobotModel,
    rollout: Rollout,
    reference_path: np.ndarray,
    energy: np.ndarray | None = None,
    reference_energy: np.ndarray | None = None,
) -> Path:
    """Write the recording to ``path`` (timeline ``frame``, one frame per control step)."""
    return write_with(path, lambda tmp: _write(tmp, model, rollout, reference_path, energy, reference_energy))
