"""A robot arm in PyBullet from its URDF: headless, joint position control within the URDF limits.

One PyBullet client per simulation (``DIRECT``, no GUI, no shared state). The base is fixed and
gravity is on. Each control period (1 / fps) runs ``substeps`` physics steps; every chain joint is
driven by PyBullet's position motor with the URDF's effort limit as its force and the URDF's velocity
limit as its speed cap, toward a target clipped into the position limits. Joints outside the chain
``base_link .. tip_link`` are held at 0, as in the Pinocchio model.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.robot_model import Pose

LOCK_FORCE_N = 1e4


@contextmanager
def native_output_silenced() -> Iterator[None]:
    """Send what C code prints to file descriptors 1 and 2 to /dev/null (PyBullet's build banner
    would otherwise precede every message of the command line on stderr)."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with native_output_silenced():
    import pybullet as p


@dataclass(frozen=True)
class SimParams:
    """Physics settings of one simulation."""

    fps: float = 30.0
    substeps: int = 8
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    gravity: float = 9.81
    seed: int = 0
    initial_noise: float = 0.0  # std (rad) of a seeded perturbation of the initial joint state

    @property
    def time_step(self) -> float:
        """Physics step (s)."""
        return 1.0 / (self.fps * self.substeps)


def _finite_effort(card: RobotCard) -> np.ndarray:
    effort = np.asarray(card.model.effort_limit, dtype=float)
    for name, value in zip(card.model.joint_names, effort, strict=True):
        if not value > 0:
            raise RobotModelError(
                f"{card.urdf}: joint '{name}' has effort limit {value}; the simulator needs a positive one"
            )
    return np.where(np.isfinite(effort), effort, LOCK_FORCE_N)


class ArmSimulation:
    """One robot of a card in its own PyBullet client; ``step`` sends one joint target per control period."""

    def __init__(self, card: RobotCard, params: SimParams = SimParams()) -> None:
        if params.fps <= 0 or params.substeps < 1:
            raise ValueError(
                f"fps must be positive and substeps at least 1, got fps={params.fps}, substeps={params.substeps}"
            )
        self.card = card
        self.model = card.model
        self.params = params
        with native_output_silenced():
            self.client = p.connect(p.DIRECT)
        try:
            self._load()
        except Exception:
            p.disconnect(physicsClientId=self.client)
            raise
        self._rng = np.random.default_rng(params.seed)
        self.peak_speed = np.zeros(self.model.dof)

    def _load(self) -> None:
        cid = self.client
        p.resetSimulation(physicsClientId=cid)
        p.setGravity(0.0, 0.0, -self.params.gravity, physicsClientId=cid)
        p.setTimeStep(self.params.time_step, physicsClientId=cid)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
        try:
            self.body = p.loadURDF(
                str(self.card.urdf),
                useFixedBase=True,
                flags=p.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=cid,
            )
        except p.error as err:
            raise RobotModelError(f"{self.card.urdf}: PyBullet cannot load it ({err})") from None
        joints: dict[str, int] = {}
        links: dict[str, int] = {p.getBodyInfo(self.body, physicsClientId=cid)[0].decode(): -1}
        movable = []
        for index in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, index, physicsClientId=cid)
            joints[info[1].decode()] = index
            links[info[12].decode()] = index
            if info[2] != p.JOINT_FIXED:
                movable.append(index)
        missing = [name for name in self.model.joint_names if name not in joints]
        if missing:
            raise RobotModelError(f"{self.card.urdf}: PyBullet finds no joint named {missing}")
        if self.card.base_link not in links:
            raise RobotModelError(f"{self.card.urdf}: PyBullet finds no link named '{self.card.base_link}'")
        self.joint_indices = [joints[name] for name in self.model.joint_names]
        self.locked_indices = [i for i in movable if i not in self.joint_indices]
        self.link_indices = links
        self.effort = _finite_effort(self.card)
        self.velocity_limit = np.where(np.isfinite(self.model.velocity_limit), self.model.velocity_limit, 1e3)
        for index in self.locked_indices:
            p.resetJointState(self.body, index, 0.0, 0.0, physicsClientId=cid)
            p.setJointMotorControl2(
                self.body,
                index,
                p.POSITION_CONTROL,
                targetPosition=0.0,
                force=LOCK_FORCE_N,
                physicsClientId=cid,
            )

    # state ---------------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> np.ndarray:
        """Place the chain at ``q`` (clipped, plus the seeded initial noise), at rest; returns the state."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.dof,):
            raise ValueError(
                f"{self.card.name}: expected {self.model.dof} joint positions {list(self.model.joint_names)}, got shape {q.shape}"
            )
        if self.params.initial_noise > 0:
            q = q + self._rng.normal(0.0, self.params.initial_noise, q.shape)
        return self.place(q)

    def place(self, q: np.ndarray) -> np.ndarray:
        """Place the chain at ``q`` (clipped), at rest, holding it there; returns the state."""
        q = self.model.clip(np.asarray(q, dtype=float))
        for index, value in zip(self.joint_indices, q, strict=True):
            p.resetJointState(self.body, index, float(value), 0.0, physicsClientId=self.client)
        for index in self.locked_indices:
            p.resetJointState(self.body, index, 0.0, 0.0, physicsClientId=self.client)
        self._command(q)
        self.peak_speed = np.zeros(self.model.dof)
        return self.q()

    def reseed(self, seed: int) -> None:
        """Restart the random stream of the initial-state noise."""
        self._rng = np.random.default_rng(seed)

    def q(self) -> np.ndarray:
        """Chain joint positions (rad), chain order."""
        states = p.getJointStates(self.body, self.joint_indices, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def qdot(self) -> np.ndarray:
        """Chain joint velocities (rad/s), chain order."""
        states = p.getJointStates(self.body, self.joint_indices, physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def ee_pose(self, q: np.ndarray | None = None) -> Pose:
        """End-effector pose in the base frame (Pinocchio FK of the simulated joints, the datasets' frame)."""
        return self.model.fk(self.q() if q is None else q)

    # control -------------------------------------------------------------------------------------
    def _command(self, target: np.ndarray) -> None:
        for index, value, force, speed in zip(
            self.joint_indices, target, self.effort, self.velocity_limit, strict=True
        ):
            p.setJointMotorControl2(
                self.body,
                index,
                p.POSITION_CONTROL,
                targetPosition=float(value),
                targetVelocity=0.0,
                force=float(force),
                maxVelocity=float(speed),
                positionGain=self.params.position_gain,
                velocityGain=self.params.velocity_gain,
                physicsClientId=self.client,
            )

    def step(self, target: np.ndarray) -> np.ndarray:
        """Drive toward ``target`` (clipped into the position limits) for one control period; returns q."""
        target = np.asarray(target, dtype=float).reshape(-1)
        if target.shape != (self.model.dof,):
            raise ValueError(
                f"{self.card.name}: expected a target of {self.model.dof} joints {list(self.model.joint_names)}, got shape {target.shape}"
            )
        if not np.isfinite(target).all():
            raise ValueError(f"{self.card.name}: joint target is not finite: {target.tolist()}")
        self._command(self.model.clip(target))
        for _ in range(self.params.substeps):
            p.stepSimulation(physicsClientId=self.client)
            self.peak_speed = np.maximum(self.peak_speed, np.abs(self.qdot()))
        return self.q()

    # geometry ------------------------------------------------------------------------------------
    def base_transform(self) -> np.ndarray:
        """4x4 pose of the card's base link in the PyBullet world."""
        index = self.link_indices[self.card.base_link]
        if index < 0:
            position, orientation = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        else:
            state = p.getLinkState(
                self.body, index, computeForwardKinematics=True, physicsClientId=self.client
            )
            position, orientation = state[4], state[5]
        out = np.eye(4)
        out[:3, :3] = np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        out[:3, 3] = position
        return out

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """Points (N, 3) from the base frame to the PyBullet world."""
        transform = self.base_transform()
        return np.asarray(points, float) @ transform[:3, :3].T + transform[:3, 3]

    def add_markers(
        self, points: np.ndarray, rgba: tuple[float, float, float, float], radius: float = 0.006
    ) -> None:
        """Small visual-only spheres at ``points`` (base frame), drawn by the renderer."""
        shape = p.createVisualShape(p.GEOM_SPHERE, radius=radius, rgbaColor=rgba, physicsClientId=self.client)
        for point in self.to_world(points):
            p.createMultiBody(
                baseMass=0,
                baseVisualShapeIndex=shape,
                basePosition=point.tolist(),
                physicsClientId=self.client,
            )

    def camera_eye(self, target: np.ndarray, points: np.ndarray) -> np.ndarray:
        """A viewpoint in front of the robot, to the side of ``points`` (base frame), seeing all of them."""
        forward = np.array(self.card.forward or (1.0, 0.0, 0.0), dtype=float)
        forward /= np.linalg.norm(forward)
        up = np.array([0.0, 0.0, 1.0])
        side = np.cross(up, forward)
        offset = float(
            (np.asarray(points, float).mean(axis=0) - self.model.joint_origins(np.zeros(self.model.dof))[0])
            @ side
        )
        direction = forward + 0.6 * np.sign(offset or 1.0) * side + 0.45 * up
        world = self.to_world(np.asarray(points, float))
        extent = max(float(np.linalg.norm(world - target, axis=1).max()), 0.05)
        return np.asarray(target, float) + 1.5 * extent * direction / np.linalg.norm(direction)

    def render(
        self,
        width: int = 320,
        height: int = 240,
        target: np.ndarray | None = None,
        eye: np.ndarray | None = None,
    ) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from the CPU renderer (works headless)."""
        if target is None or eye is None:
            points = self.model.joint_origins(self.q())
            target = self.to_world(points).mean(axis=0) if target is None else target
            eye = self.camera_eye(target, points) if eye is None else eye
        view = p.computeViewMatrix([float(v) for v in eye], [float(v) for v in target], [0.0, 0.0, 1.0])
        far = 10.0 * float(np.linalg.norm(np.asarray(eye) - np.asarray(target))) + 1.0
        projection = p.computeProjectionMatrixFOV(fov=45.0, aspect=width / height, nearVal=0.01, farVal=far)
        _, _, rgba, _, _ = p.getCameraImage(
            width, height, view, projection, renderer=p.ER_TINY_RENDERER, physicsClientId=self.client
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    # lifetime ------------------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self.client is not None and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = None  # type: ignore[assignment]

    def __enter__(self) -> ArmSimulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()
