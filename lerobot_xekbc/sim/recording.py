"""A Rerun recording of a rollout: the robot from its URDF, reference and rollout trails, errors, energy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.outputs import write_with
from lerobot_xekbc.sim.rollout import Rollout
from lerobot_xekbc.viz.recording import open_recording, send_series, set_frame
from lerobot_xekbc.viz.robot import RobotDrawing
from lerobot_xekbc.viz.skeleton import log_trail

REFERENCE_COLOR = (40, 170, 80)
ROLLOUT_COLOR = (60, 120, 230)


def sim_blueprint(with_energy: bool) -> rrb.Blueprint:
    """The 3D scene on top; the end-effector error and the energy below."""
    plots = [rrb.TimeSeriesView(name="end-effector error (m)", origin="plots/ee_error_m")]
    if with_energy:
        plots.append(rrb.TimeSeriesView(name="embodiment energy", origin="plots/energy"))
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Spatial3DView(name="rollout", origin="world"), rrb.Horizontal(*plots), row_shares=[3, 2]
        ),
        collapse_panels=True,
    )


def _write(
    path: Path,
    model: RobotModel,
    rollout: Rollout,
    reference_path: np.ndarray,
    energy: np.ndarray | None,
    reference_energy: np.ndarray | None,
) -> None:
    rec = open_recording(path, recording_name=f"sim-eval {model.name}")
    rec.send_blueprint(sim_blueprint(energy is not None))
    drawing = RobotDrawing(model, "world/robot")
    drawing.log_geometry(rec)
    log_trail(rec, "world/reference_trail", reference_path, REFERENCE_COLOR)
    log_trail(rec, "world/rollout_trail", rollout.positions, ROLLOUT_COLOR)
    for frame, q in enumerate(rollout.q):
        set_frame(rec, frame, rollout.fps)
        drawing.log_pose(rec, q)
        rec.log(
            "world/rollout_tip", rr.Points3D([rollout.positions[frame]], colors=[ROLLOUT_COLOR], radii=0.01)
        )
        rec.log(
            "world/reference_tip", rr.Points3D([reference_path[frame]], colors=[REFERENCE_COLOR], radii=0.008)
        )
    send_series(
        rec, "plots/ee_error_m", np.linalg.norm(rollout.positions - reference_path, axis=1), rollout.fps
    )
    if energy is not None:
        send_series(rec, "plots/energy/rollout", np.asarray(energy, float), rollout.fps)
    if reference_energy is not None:
        send_series(rec, "plots/energy/reference", np.asarray(reference_energy, float), rollout.fps)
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
