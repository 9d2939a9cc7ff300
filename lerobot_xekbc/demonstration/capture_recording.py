"""A Rerun recording of a multi-camera capture: each camera as a pinhole at its pose, the
demonstrator's 2D detections in each camera's image plane, the triangulated skeleton in 3D and
each camera's reprojection error over time.

The 2D detections are drawn as OpenPose wrote them (distorted pixels); the pinhole carries the
intrinsics only, so near the image borders of a strongly distorted lens the rays drawn from a
detection pass beside the skeleton by the lens distortion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from lerobot_xekbc.skeleton.multiview import MultiviewCapture
from lerobot_xekbc.viz.recording import open_recording, send_series, set_frame
from lerobot_xekbc.viz.skeleton import log_skeleton

IMAGE_PLANE_M = 0.4
"""Distance (m) at which each camera's image plane is drawn in 3D."""
DETECTION_COLOR = (250, 200, 40)


def camera_entity(name: str) -> str:
    """The entity path of one camera (its pose); the pinhole and detections are under ``/image``."""
    return f"world/cameras/{name}"


def capture_blueprint(capture: MultiviewCapture) -> rrb.Blueprint:
    """The 3D scene on the left; each camera's image plane and the reprojection errors on the right."""
    images = [
        rrb.Spatial2DView(name=cam.name, origin=f"{camera_entity(cam.name)}/image") for cam in capture.cameras
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="capture", origin="world"),
            rrb.Vertical(
                rrb.Grid(*images),
                rrb.TimeSeriesView(name="reprojection error (px)", origin="plots/reprojection_error"),
                row_shares=[3, 2],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def log_capture(rec: rr.RecordingStream, capture: MultiviewCapture) -> None:
    """Log the cameras, the 2D detections, the skeleton and the per-camera reprojection errors."""
    seq = capture.sequence
    rot = capture.world_from_calibration
    with np.errstate(invalid="ignore"):
        per_frame = np.nanmean(np.where(capture.used, capture.view_error_px, np.nan), axis=1)  # (T, C)
    for c, cam in enumerate(capture.cameras):
        entity = camera_entity(cam.name)
        rec.log(entity, rr.Transform3D(translation=rot @ cam.centre, mat3x3=rot @ cam.R.T), static=True)
        size = cam.size or (int(round(2 * cam.K[0, 2])), int(round(2 * cam.K[1, 2])))
        rec.log(
            f"{entity}/image",
            rr.Pinhole(
                image_from_camera=cam.K,
                resolution=list(size),
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=IMAGE_PLANE_M,
            ),
            static=True,
        )
        for frame in range(seq.num_frames):
            set_frame(rec, frame, seq.fps)
            seen = capture.pixels[frame, c, :, 2] > 0
            rec.log(
                f"{entity}/image/detections",
                rr.Points2D(capture.pixels[frame, c, seen, :2], colors=DETECTION_COLOR, radii=4.0),
            )
        send_series(rec, f"plots/reprojection_error/{cam.name}", per_frame[:, c], seq.fps, name=cam.name)
    log_skeleton(rec, "world/human/skeleton", seq)


def record_capture(capture: MultiviewCapture, path: str | Path) -> Path:
    """Write a recording of ``capture`` to ``path`` and return it."""
    path = Path(path)
    rec = open_recording(path, recording_name="triangulated capture")
    rec.send_blueprint(capture_blueprint(capture))
    log_capture(rec, capture)
    rec.flush()
    rec.disconnect()
    return path
