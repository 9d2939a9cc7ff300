"""A Rerun recording of a demonstration: skeleton, fitted arm, wrist trail and arm angles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from lerobot_xekbc.demonstration import Demonstration, world_arm_points
from lerobot_xekbc.viz.palette import ARM_MODEL_COLOR
from lerobot_xekbc.viz.recording import open_recording, send_series, set_frame
from lerobot_xekbc.viz.skeleton import log_joint_angles, log_skeleton, log_trail, skeleton_points
from lerobot_xekbc.viz.views import facing, framed_view

FIT_COLOR = ARM_MODEL_COLOR


def demonstrator_view(demo: Demonstration, entity: str = "world/human") -> rrb.Spatial3DView:
    """A 3D view of the demonstrator (``entity``), framed on the body over the whole demo and facing
    the path of the wrist from in front of the shoulder."""
    arm = world_arm_points(demo)
    direction = facing(arm[:, -1], base=arm[0, 0])
    return framed_view("demonstrator", entity, skeleton_points(demo.sequence), direction)


def demonstration_blueprint(demo: Demonstration) -> rrb.Blueprint:
    """The demonstrator's 3D view on the left, the arm angles and elbow flexion on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            demonstrator_view(demo),
            rrb.Vertical(
                rrb.TimeSeriesView(name="human arm angles (deg)", origin="plots/human/q"),
                rrb.TimeSeriesView(
                    name="elbow flexion from keypoints (deg)", origin="plots/human/elbow_flexion"
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def log_demonstration(rec: rr.RecordingStream, demo: Demonstration, entity: str = "world/human") -> None:
    """Log the skeleton (as read, gaps filled), the fitted arm model and the angle plots."""
    seq = demo.sequence
    log_skeleton(rec, f"{entity}/skeleton", seq)
    arm = world_arm_points(demo)
    for frame in range(seq.num_frames):
        set_frame(rec, frame, seq.fps)
        rec.log(f"{entity}/arm_model", rr.LineStrips3D([arm[frame]], colors=FIT_COLOR, radii=0.008))
    log_trail(rec, f"{entity}/wrist_trail", arm[:, -1], FIT_COLOR)
    log_joint_angles(rec, "plots/human/q", demo.motion.joint_names, demo.motion.q, seq.fps)
    send_series(rec, "plots/human/elbow_flexion/keypoints", np.degrees(demo.motion.elbow_flexion), seq.fps)


def record_demonstration(demo: Demonstration, path: str | Path) -> Path:
    """Write a recording of ``demo`` to ``path`` and return it."""
    path = Path(path)
    rec = open_recording(path, recording_name=f"demo {Path(demo.path).name}")
    rec.send_blueprint(demonstration_blueprint(demo))
    log_demonstration(rec, demo)
    rec.flush()
    rec.disconnect()
    return path
