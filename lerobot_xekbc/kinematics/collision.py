"""Self-collision and floor clearance of a chain, from the URDF's collision geometry (Pinocchio + coal).

The chain's collision objects are paired with each other (links not joined by one joint) and with
the floor plane the card declares (a half-space below ``z = floor`` in the base frame). Pairs that
already touch at the card's home pose, or at more than half of the configurations inside the joint
limits, are modelling overlaps (a shoulder cap inside the torso, two wrist shells around the joint
between them) and are not checked (:attr:`CollisionModel.skipped`); every other pair must keep a
positive distance on every frame.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.robot_model import RobotModel, full_pinocchio_model
from lerobot_xekbc.kinematics.urdf import pinocchio_ready_xml, read_urdf
from lerobot_xekbc.resources import example_robot_data_dir

FLOOR_NAME = "floor"
# A pair in contact at more than half of all configurations is two simplified shapes overlapping
# around the joints between them (the iiwa's links 5 and 7 around its wrist), not a motion to avoid.
OFTEN_IN_COLLISION = 0.5
FREQUENCY_SAMPLES = 400


def mesh_folders(urdf: str | Path) -> list[str]:
    """Where ``package://`` meshes are looked for: the URDF's folder and its parents, and the share
    folder of example-robot-data (whose URDFs name their meshes that way)."""
    folders = [str(parent) for parent in list(Path(urdf).resolve().parents)[:4]]
    try:
        share = example_robot_data_dir().parent
        folders += [str(share.parent), str(share)]
    except FileNotFoundError:
        pass
    return folders


@dataclass(frozen=True)
class ClearanceReport:
    """Per frame: the smallest distance (m) between checked pairs, and which frames collide."""

    self_distance: np.ndarray  # (T,) smallest distance between two links (inf without pairs)
    floor_distance: np.ndarray  # (T,) smallest distance of a link to the floor (inf without a floor)

    @property
    def self_collision_frames(self) -> int:
        return int((self.self_distance < 0.0).sum())

    @property
    def floor_frames(self) -> int:
        return int((self.floor_distance < 0.0).sum())

    @property
    def min_clearance(self) -> float:
        return float(min(self.self_distance.min(initial=np.inf), self.floor_distance.min(initial=np.inf)))


def convex_hulls(geometry: pin.GeometryModel) -> None:
    """Replace every mesh by its convex hull, in place. Distances between triangle meshes of
    thousands of faces (the SO-101's STL files) cost half a second per configuration; between
    their hulls, microseconds. A hull contains its mesh, so it never misses a contact the mesh has
    (it may report one where a concave part of the mesh would pass)."""
    for obj in geometry.geometryObjects:
        mesh = obj.geometry
        if isinstance(mesh, coal.BVHModelBase):
            mesh.buildConvexHull(True, "Qt")
            obj.geometry = mesh.convex


class CollisionModel:
    """The chain's collision objects and the pairs that must stay apart."""

    def __init__(
        self, robot: RobotModel, floor: float | None = None, reference_q: np.ndarray | None = None
    ) -> None:
        description = read_urdf(robot.source)
        xml = pinocchio_ready_xml(description)
        full = full_pinocchio_model(description)  # joint frames renamed where a link shares the name
        try:
            geometry = pin.buildGeomFromUrdfString(
                full, xml, pin.GeometryType.COLLISION, package_dirs=mesh_folders(robot.source)
            )
        except (RuntimeError, ValueError, OSError) as err:
            raise RobotModelError(
                f"{robot.source}: cannot load the collision geometry ({str(err).splitlines()[0]})"
            ) from None
        to_lock = [jid for jid in range(1, full.njoints) if full.names[jid] not in robot.joint_names]
        model, geometry = (
            pin.buildReducedModel(full, geometry, to_lock, pin.neutral(full)) if to_lock else (full, geometry)
        )
        self.robot = robot
        self.model = robot.pinocchio_model
        if tuple(model.names[1:]) != robot.joint_names:
            raise ValueError(f"{robot.source}: the collision model's joints differ from the chain's")
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.zeros(robot.dof))
        base = data.oMf[robot.base_frame_id]
        # Only the objects carried by the chain's joints, or fixed before them, take part.
        self.floor_id: int | None = None
        if floor is not None:
            normal = base.rotation @ np.array([0.0, 0.0, 1.0])
            offset = float(normal @ (base.translation + base.rotation @ np.array([0.0, 0.0, floor])))
            plane = pin.GeometryObject(FLOOR_NAME, 0, 0, pin.SE3.Identity(), coal.Halfspace(normal, offset))
            self.floor_id = geometry.addGeometryObject(plane)
        convex_hulls(geometry)
        self.geometry = geometry
        self.parents = np.array([obj.parentJoint for obj in geometry.geometryObjects])
        reference = np.zeros(robot.dof) if reference_q is None else np.asarray(reference_q, float)
        candidates = []
        for a in range(geometry.ngeoms):
            for b in range(a + 1, geometry.ngeoms):
                if self.floor_id in (a, b):
                    other = b if a == self.floor_id else a
                    if self.parents[other] >= 1:
                        candidates.append((a, b))
                elif abs(int(self.parents[a]) - int(self.parents[b])) > 1:
                    candidates.append((a, b))
        for a, b in candidates:
            geometry.addCollisionPair(pin.CollisionPair(a, b))
        self.data = self.model.createData()
        self.geometry_data = pin.GeometryData(geometry)
        self._indices = list(range(len(candidates)))
        at_reference = self._distances(reference)
        often = self._collision_frequency(robot, len(candidates)) > OFTEN_IN_COLLISION
        self.skipped = [candidates[i] for i in range(len(candidates)) if at_reference[i] <= 0.0 or often[i]]
        for index in reversed(range(len(candidates))):
            if at_reference[index] <= 0.0 or often[index]:
                geometry.removeCollisionPair(pin.CollisionPair(*candidates[index]))
        self.geometry_data = pin.GeometryData(geometry)
        self.pairs = [(int(p.first), int(p.second)) for p in geometry.collisionPairs]
        self._margin = 0.0
        self.is_floor_pair = np.array([self.floor_id in pair for pair in self.pairs], dtype=bool)
        self._indices = list(range(len(self.pairs)))  # the pairs this view reads (all of them)

    def restricted(self, indices: list[int]) -> CollisionModel:
        """A view that computes and reads only the given pairs (indices into :attr:`pairs`), for
        the solver's few close pairs: reading every pair's result costs more than computing it."""
        view = copy.copy(self)
        view.data = self.model.createData()
        view.geometry_data = pin.GeometryData(self.geometry)
        view.geometry_data.deactivateAllCollisionPairs()
        for index in indices:
            view.geometry_data.activateCollisionPair(int(index))
        view.pairs = [self.pairs[int(i)] for i in indices]
        view.is_floor_pair = self.is_floor_pair[list(indices)] if len(indices) else np.zeros(0, dtype=bool)
        view._indices = [int(i) for i in indices]
        view._margin = 0.0
        return view

    def _collision_frequency(self, robot: RobotModel, count: int) -> np.ndarray:
        """Per candidate pair, the fraction of configurations drawn uniformly inside the joint limits
        (a fixed draw, so the model is the same on every run) at which the pair is in contact."""
        rng = np.random.default_rng(0)
        lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        samples = rng.uniform(lower, upper, (FREQUENCY_SAMPLES, robot.dof))
        hits = np.zeros(count)
        for q in samples:
            hits += self._distances(q) <= 0.0
        return hits / FREQUENCY_SAMPLES

    @property
    def num_pairs(self) -> int:
        return len(self.pairs)

    def _distances(self, q: np.ndarray) -> np.ndarray:
        pin.computeDistances(self.model, self.data, self.geometry, self.geometry_data, q)
        results = self.geometry_data.distanceResults
        return np.array([results[i].min_distance for i in self._indices])

    def near(self, q: np.ndarray, margin: float) -> bool:
        """Whether any checked pair is closer than ``margin`` at ``q`` (a collision query with that
        security margin: much cheaper than reading every pair's distance)."""
        if self._margin != margin:
            for request in self.geometry_data.collisionRequests:
                request.security_margin = margin
            self._margin = margin
        return bool(
            pin.computeCollisions(
                self.model, self.data, self.geometry, self.geometry_data, np.asarray(q, float), False
            )
        )

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance (m) of every checked pair at one configuration (negative = penetration)."""
        return self._distances(np.asarray(q, float))

    def clearance(self, trajectory: np.ndarray) -> ClearanceReport:
        """The smallest self and floor distances on every frame of a joint trajectory."""
        frames = len(trajectory)
        self_distance = np.full(frames, np.inf)
        floor_distance = np.full(frames, np.inf)
        if self.num_pairs:
            for t, q in enumerate(np.asarray(trajectory, float)):
                d = self._distances(q)
                if (~self.is_floor_pair).any():
                    self_distance[t] = d[~self.is_floor_pair].min()
                if self.is_floor_pair.any():
                    floor_distance[t] = d[self.is_floor_pair].min()
        return ClearanceReport(self_distance, floor_distance)

    def active_rows(self, q: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """Distances below ``margin`` at one configuration and their gradients d(distance)/dq: (m,), (m, n)."""
        q = np.asarray(q, float)
        d = self._distances(q)
        close = np.flatnonzero(d < margin)
        if not close.size:
            return np.zeros(0), np.zeros((0, self.robot.dof))
        pin.computeJointJacobians(self.model, self.data, q)
        gradients = np.zeros((close.size, self.robot.dof))
        for row, index in enumerate(close):
            first, second = self.pairs[index]
            result = self.geometry_data.distanceResults[self._indices[int(index)]]
            normal = np.asarray(result.normal)
            gradient = np.zeros(self.robot.dof)
            for obj, point, sign in (
                (first, result.getNearestPoint1(), -1.0),
                (second, result.getNearestPoint2(), 1.0),
            ):
                joint = int(self.parents[obj])
                if joint == 0:
                    continue
                J = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
                arm = np.asarray(point) - self.data.oMi[joint].translation
                gradient += sign * normal @ (J[:3] - pin.skew(arm) @ J[3:])
            gradients[row] = gradient
        return d[close], gradients
