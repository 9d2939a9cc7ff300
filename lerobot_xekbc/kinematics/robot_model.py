"""A serial arm between two links of any URDF, on Pinocchio.

The chain from ``base_link`` to ``tip_link`` is extracted; every other joint of the file is locked,
so full-body descriptions work the same as single-arm ones. Poses, Jacobians and joint origins are
expressed in the base link's frame. Links are looked up by name and type (a link and a joint may
share a name, as in full-body NAO descriptions).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.urdf import (
    UrdfDescription,
    check_chain_joints,
    link_visuals,
    parse_urdf,
    pinocchio_ready_xml,
    read_urdf,
)

# Below this summed link length (m) a chain cannot scale a demonstration (d of eq. 1 would be ~0).
MIN_CHAIN_LENGTH = 1e-6
# Pinocchio's model reduction looks frames up by name alone; joint frames that share a link's name
# get this suffix so that every lookup of a link stays unambiguous.
JOINT_FRAME_SUFFIX = " (joint)"


def full_pinocchio_model(description: UrdfDescription) -> pin.Model:
    """Pinocchio model of the whole file, joint frames renamed where a link has the same name, and
    so is a joint named like its own parent link (SO-100's 'gripper'): locked out of a chain, it
    becomes a fixed frame of its name, which the reduced model's lookup of that link would also match."""
    model = pin.buildModelFromXML(pinocchio_ready_xml(description))
    names = [frame.name for frame in model.frames]
    links = {frame.name for frame in model.frames if frame.type == pin.FrameType.BODY}
    for frame in model.frames:
        if frame.type != pin.FrameType.BODY and frame.name in links:
            renamed = frame.name + JOINT_FRAME_SUFFIX
            while renamed in names:
                renamed += "'"
            names.append(renamed)
            frame.name = renamed
    named_like_parent = {joint.name for joint in description.joints if joint.name == joint.parent}
    for joint_id in range(1, model.njoints):
        if model.names[joint_id] in named_like_parent:
            model.names[joint_id] += JOINT_FRAME_SUFFIX
    return model


@dataclass(frozen=True)
class Pose:
    """A rigid pose: position (3,) in metres and rotation matrix (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray

    def as_matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.position
        return out


class RobotModel:
    """Kinematics of the chain ``base_link -> tip_link``: FK, Jacobians, limits, link lengths, scale d."""

    def __init__(
        self,
        description: UrdfDescription,
        base_link: str,
        tip_link: str,
        locked_positions: Mapping[str, float] | None = None,
        name: str | None = None,
    ) -> None:
        chain = description.chain(base_link, tip_link)
        check_chain_joints(description, chain)
        moving = [joint for joint in chain if joint.type != "fixed"]
        if not moving:
            raise RobotModelError(
                f"{description.source}: no moving joint between '{base_link}' and '{tip_link}'"
            )
        self.name = name or description.robot_name or Path(description.source).stem
        self.source = description.source
        self.base_link = base_link
        self.tip_link = tip_link
        self.joint_names: tuple[str, ...] = tuple(joint.name for joint in moving)
        self.joint_types: tuple[str, ...] = tuple(joint.type for joint in moving)
        self.lower = np.array([joint.lower for joint in moving])
        self.upper = np.array([joint.upper for joint in moving])
        self.velocity_limit = np.array([joint.velocity for joint in moving])
        self.effort_limit = np.array([joint.effort for joint in moving])
        self.urdf_axes = np.array([joint.axis for joint in moving])
        self.visuals = tuple(link_visuals(description))

        full = full_pinocchio_model(description)
        unknown = set(locked_positions or {}) - {j.name for j in description.joints}
        if unknown:
            raise RobotModelError(f"{description.source}: locked joints {sorted(unknown)} do not exist")
        q_ref = pin.neutral(full)
        for joint_id in range(1, full.njoints):
            joint_name = full.names[joint_id].removesuffix(JOINT_FRAME_SUFFIX)
            if locked_positions and joint_name in locked_positions and full.joints[joint_id].nq == 1:
                q_ref[full.joints[joint_id].idx_q] = locked_positions[joint_name]
        to_lock = [jid for jid in range(1, full.njoints) if full.names[jid] not in self.joint_names]
        self._model = pin.buildReducedModel(full, to_lock, q_ref) if to_lock else full
        self._data = self._model.createData()
        kept = tuple(self._model.names[1:])
        if kept != self.joint_names:
            raise RobotModelError(
                f"{description.source}: Pinocchio kept joints {kept}, expected the chain {self.joint_names}"
            )
        self._joint_ids = list(range(1, self._model.njoints))
        self._base_frame = self._frame_id(base_link)
        self._tip_frame = self._frame_id(tip_link)
        origins = self.joint_origins(np.zeros(self.dof))
        self.link_lengths: np.ndarray = np.linalg.norm(np.diff(origins, axis=0), axis=1)
        if not self.scale_constant > MIN_CHAIN_LENGTH:
            raise RobotModelError(
                f"{description.source}: the chain '{base_link}' -> '{tip_link}' has links of zero length only "
                f"(joints {list(self.joint_names)} and the tip coincide), so its scale d would be 0"
            )

    # construction -----------------------------------------------------------------------------
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        base_link: str,
        tip_link: str,
        locked_positions: Mapping[str, float] | None = None,
        name: str | None = None,
    ) -> RobotModel:
        """Build the chain model of a URDF file."""
        return cls(read_urdf(path), base_link, tip_link, locked_positions, name)

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        base_link: str,
        tip_link: str,
        source: str = "<urdf string>",
        locked_positions: Mapping[str, float] | None = None,
        name: str | None = None,
    ) -> RobotModel:
        """Build the chain model of URDF text; ``source`` names it in errors."""
        return cls(parse_urdf(xml, source), base_link, tip_link, locked_positions, name)

    def _frame_id(self, link: str) -> int:
        if not self._model.existFrame(link, pin.FrameType.BODY):
            raise RobotModelError(f"{self.source}: link '{link}' has no frame in the model")
        return self._model.getFrameId(link, pin.FrameType.BODY)

    # sizes and limits -------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of moving joints in the chain."""
        return len(self.joint_names)

    @property
    def scale_constant(self) -> float:
        """d of eq. (1): the summed lengths of the moving links, first joint to tip."""
        return float(self.link_lengths.sum())

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Joint positions projected into the limits."""
        return np.clip(q, self.lower, self.upper)

    def limit_violations(self, q: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
        """Boolean mask of the entries of ``q`` (..., dof) outside the limits."""
        q = np.asarray(q)
        return (q < self.lower - tolerance) | (q > self.upper + tolerance)

    # kinematics --------------------------------------------------------------------------------
    def _as_q(self, q: np.ndarray | None) -> np.ndarray:
        if q is None:
            return np.zeros(self.dof)
        q = np.asarray(q, dtype=float)
        if q.shape != (self.dof,):
            raise ValueError(
                f"{self.name}: expected {self.dof} joint positions {self.joint_names}, got shape {q.shape}"
            )
        return q

    def _update(self, q: np.ndarray | None) -> pin.SE3:
        pin.forwardKinematics(self._model, self._data, self._as_q(q))
        pin.updateFramePlacements(self._model, self._data)
        return self._data.oMf[self._base_frame]

    def fk(self, q: np.ndarray | None = None) -> Pose:
        """End-effector pose in the base frame."""
        base = self._update(q)
        tip = base.actInv(self._data.oMf[self._tip_frame])
        return Pose(tip.translation.copy(), tip.rotation.copy())

    def fk_se3(self, q: np.ndarray | None = None) -> pin.SE3:
        """End-effector pose in the base frame as a Pinocchio SE3."""
        base = self._update(q)
        return base.actInv(self._data.oMf[self._tip_frame])

    def joint_origins(self, q: np.ndarray | None = None) -> np.ndarray:
        """Positions (dof + 1, 3) of every joint origin and of the tip, in the base frame."""
        base = self._update(q)
        points = [base.actInv(self._data.oMi[jid]).translation for jid in self._joint_ids]
        points.append(base.actInv(self._data.oMf[self._tip_frame]).translation)
        return np.array(points)

    def joint_axes(self, q: np.ndarray | None = None) -> np.ndarray:
        """Unit rotation axes (dof, 3) of the joints in the base frame."""
        q = self._as_q(q)
        base = self._update(q)
        jacobian = np.asarray(pin.computeJointJacobians(self._model, self._data, q)).reshape(6, self.dof)
        return (base.rotation.T @ jacobian[3:, :]).T.copy()

    def jacobian(self, q: np.ndarray | None = None) -> np.ndarray:
        """Tip Jacobian (6, dof): linear velocity of the tip origin then angular velocity, base axes."""
        q = self._as_q(q)
        base = self._update(q)
        jac = pin.computeFrameJacobian(self._model, self._data, q, self._tip_frame, pin.LOCAL_WORLD_ALIGNED)
        jac = np.asarray(jac).reshape(6, self.dof)
        rot = base.rotation.T
        return np.vstack((rot @ jac[:3], rot @ jac[3:]))

    def link_placements(self, q: np.ndarray | None = None) -> dict[str, Pose]:
        """Pose of every link frame of the reduced model in the base frame (for drawing)."""
        base = self._update(q)
        out: dict[str, Pose] = {}
        for frame in self._model.frames:
            if frame.type == pin.FrameType.BODY:
                placement = base.actInv(
                    self._data.oMf[self._model.getFrameId(frame.name, pin.FrameType.BODY)]
                )
                out[frame.name] = Pose(placement.translation.copy(), placement.rotation.copy())
        return out

    @property
    def pinocchio_model(self) -> pin.Model:
        """The reduced Pinocchio model (chain joints only)."""
        return self._model

    @property
    def tip_frame_id(self) -> int:
        """Frame id of the tip in :attr:`pinocchio_model`."""
        return self._tip_frame

    @property
    def base_frame_id(self) -> int:
        """Frame id of the base in :attr:`pinocchio_model`."""
        return self._base_frame

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, {self.base_link!r} -> {self.tip_link!r}, joints={list(self.joint_names)})"
