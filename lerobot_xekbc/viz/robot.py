"""Draw a robot arm in Rerun from its URDF: its visuals per link, posed by Pinocchio FK.

Each link is an entity ``<entity>/<link>`` whose transform is logged per frame; its visuals
(primitives, and the URDF's own mesh files as ``Asset3D`` where they are on disk) are static
children, so the scene tree mirrors the robot's links. A line through the joint origins
(``<entity>/chain``) shows every arm, whatever its visuals.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import rerun as rr

from lerobot_xekbc.kinematics.meshes import resolve_mesh
from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.viz.palette import ROBOT_BODY_COLOR, ROBOT_CHAIN_COLOR

DEFAULT_COLOR = (*ROBOT_BODY_COLOR, 255)


def _rgba(rgba: tuple[float, float, float, float] | None) -> tuple[int, int, int, int]:
    if rgba is None:
        return DEFAULT_COLOR
    return tuple(int(round(255 * max(0.0, min(1.0, c)))) for c in rgba)  # type: ignore[return-value]


class RobotDrawing:
    """Logs one robot's geometry once and its pose for any joint vector."""

    def __init__(self, model: RobotModel, entity: str) -> None:
        self.model = model
        self.entity = entity.rstrip("/")
        self.links = tuple(model.link_placements(np.zeros(model.dof)))

    def log_geometry(self, rec: rr.RecordingStream) -> None:
        """Every link's visuals, static, in the link frames; a mesh whose file is missing is left
        out (the joint-origin line still shows the arm)."""
        counts: dict[str, int] = {}
        for visual in self.model.visuals:
            if visual.link not in self.links:
                continue
            mesh = resolve_mesh(visual.mesh, self.model.source) if visual.shape == "mesh" else None
            if visual.shape == "mesh" and mesh is None:
                continue
            index = counts.get(visual.link, 0)
            counts[visual.link] = index + 1
            path = f"{self.entity}/{visual.link}/visual_{index}"
            rotation = pin.rpy.rpyToMatrix(*visual.rpy)
            color = _rgba(visual.rgba)
            if mesh is not None:
                rec.log(
                    path,
                    rr.Transform3D(translation=visual.xyz, mat3x3=rotation, scale=visual.size),
                    static=True,
                )
                rec.log(path, rr.Asset3D(path=mesh, albedo_factor=color), static=True)
                continue
            rec.log(path, rr.Transform3D(translation=visual.xyz, mat3x3=rotation), static=True)
            if visual.shape == "box":
                archetype = rr.Boxes3D(half_sizes=[np.array(visual.size) / 2], colors=[color])
            elif visual.shape == "cylinder":
                archetype = rr.Cylinders3D(lengths=[visual.size[1]], radii=[visual.size[0]], colors=[color])
            else:
                archetype = rr.Ellipsoids3D(half_sizes=[[visual.size[0]] * 3], colors=[color])
            rec.log(path, archetype, static=True)

    def log_pose(self, rec: rr.RecordingStream, q: np.ndarray) -> None:
        """Link transforms and the joint-origin line for joint positions ``q`` (current time)."""
        for link, pose in self.model.link_placements(q).items():
            rec.log(f"{self.entity}/{link}", rr.Transform3D(translation=pose.position, mat3x3=pose.rotation))
        rec.log(
            f"{self.entity}/chain",
            rr.LineStrips3D([self.model.joint_origins(q)], colors=[ROBOT_CHAIN_COLOR], radii=0.004),
        )

    def motion_points(self, q: np.ndarray, samples: int = 24) -> np.ndarray:
        """The joint origins (base frame) at ``samples`` frames spread over the motion ``q`` (T, dof):
        where the arm goes, for framing a view on it."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        frames = np.unique(np.linspace(0, len(q) - 1, min(samples, len(q))).round().astype(int))
        return np.concatenate([self.model.joint_origins(q[frame]) for frame in frames])
