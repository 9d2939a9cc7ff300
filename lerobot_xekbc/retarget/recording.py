"""A Rerun recording of a retargeting run: the demonstrator and every robot side by side, each in a
3D view of its own that opens framed on its motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.demonstration.recording import demonstrator_view, log_demonstration
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.viz.palette import method_color
from lerobot_xekbc.viz.recording import open_recording, send_series, set_frame
from lerobot_xekbc.viz.robot import RobotDrawing
from lerobot_xekbc.viz.skeleton import log_joint_angles, log_trail
from lerobot_xekbc.viz.views import facing, framed_view

METHODS = ("ik", "jam", "imk")
METHOD_COLORS = {method: method_color(method) for method in ("target", *METHODS)}
ROBOT_SPACING_M = 1.5


def scene_views(
    demo: Demonstration, results: list[RetargetResult], cards: dict[str, RobotCard] | None = None
) -> list[rrb.Spatial3DView]:
    """One 3D view per embodiment: the demonstrator framed on its body, facing the wrist's path; each
    robot (``world/robots/<name>``) framed on its arm over the motion and its target and method
    paths, facing the IMK path."""
    views = [demonstrator_view(demo)]
    for result in results:
        card = (cards or {}).get(result.robot) or load_card(result.robot)
        drawing = RobotDrawing(card.model, f"world/robots/{result.robot}/arm")
        paths = [result.target_positions] + [result.method(method).positions for method in METHODS]
        points = np.concatenate([drawing.motion_points(result.imk.q), *paths])
        direction = facing(result.imk.positions, base=np.zeros(3))
        views.append(framed_view(result.robot, f"world/robots/{result.robot}", points, direction))
    return views


def retargeting_blueprint(scenes: list[rrb.Spatial3DView], robots: list[str]) -> rrb.Blueprint:
    """The embodiments' 3D views in a grid on top, each robot's IMK joint angles and targets below."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Grid(*scenes),
            rrb.Horizontal(
                *[rrb.TimeSeriesView(name=f"{r} joint angles (deg)", origin=f"plots/{r}") for r in robots]
            ),
            row_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def log_result(
    rec: rr.RecordingStream, result: RetargetResult, origin: np.ndarray, card: RobotCard | None = None
) -> None:
    """One robot: its arm following q_IMK, the target and method trails, and angle plots."""
    entity = f"world/robots/{result.robot}"
    rec.log(entity, rr.Transform3D(translation=origin), static=True)
    drawing = RobotDrawing((card or load_card(result.robot)).model, f"{entity}/arm")
    drawing.log_geometry(rec)
    log_trail(rec, f"{entity}/trails/target", result.target_positions, METHOD_COLORS["target"])
    for method in METHODS:
        log_trail(rec, f"{entity}/trails/{method}", result.method(method).positions, METHOD_COLORS[method])
    for frame in range(result.num_frames):
        set_frame(rec, frame, result.fps)
        drawing.log_pose(rec, result.imk.q[frame])
        rec.log(
            f"{entity}/tip",
            rr.Points3D([result.imk.positions[frame]], colors=[METHOD_COLORS["imk"]], radii=0.015),
        )
        rec.log(
            f"{entity}/target",
            rr.Points3D([result.target_positions[frame]], colors=[METHOD_COLORS["target"]], radii=0.012),
        )
    log_joint_angles(rec, f"plots/{result.robot}/imk", result.joint_names, result.imk.q, result.fps)
    for j, (name, source) in enumerate(result.correspondence):
        if source is not None:
            send_series(
                rec, f"plots/{result.robot}/q_target/{name}", np.degrees(result.q_target[:, j]), result.fps
            )


def record_retargeting(
    demo: Demonstration,
    results: list[RetargetResult],
    path: str | Path,
    cards: dict[str, RobotCard] | None = None,
) -> Path:
    """The skeleton at the origin and each robot 1.5 m further along -y, to ``path`` (``cards`` by robot
    name, for cards that are not bundled)."""
    path = Path(path)
    rec = open_recording(path, recording_name=f"retarget {Path(demo.path).name}")
    rec.send_blueprint(retargeting_blueprint(scene_views(demo, results, cards), [r.robot for r in results]))
    log_demonstration(rec, demo)
    shoulder = demo.sequence.keypoints[0, 2, :3]
    for i, result in enumerate(results):
        origin = np.array([shoulder[0], shoulder[1] - ROBOT_SPACING_M * (i + 1), 0.0])
        log_result(rec, result, origin, (cards or {}).get(result.robot))
    rec.flush()
    rec.disconnect()
    return path
