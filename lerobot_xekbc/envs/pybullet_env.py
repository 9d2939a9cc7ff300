"""A gymnasium env: one robot in PyBullet tracking an episode of its dataset (observation = joint state).

Observation ``{"agent_pos": q}`` (plus ``"environment_state": q`` when asked), which LeRobot maps to
``observation.state`` / ``observation.environment_state``; action = the next joint target. Both are
in the dataset's units (rad for URDF angles; an SO-101 dataset's degrees and its gripper, which is
not simulated and reads back its last command), converted to and from the simulated joints by
``sim.boundary.UnitsBoundary``; the spaces are the joint limits in those units. Each target passes
the card's ``CollisionGuard`` (unless ``collision_guard`` is off) before it is sent; ``info`` says
whether the guard changed it (``guard_changed``).
Reward per step = exp(-e / tolerance), e = end-effector distance (m) to the reference frame (its last
frame after the episode's end). An episode runs ``sim.metrics.evaluation_steps`` of the reference's
length (half as long again, so that a slower policy can complete the path) and succeeds when the
rollout follows the reference as ``xekbc sim-eval`` says it does (``sim.metrics.follows``: the path in
order within a quarter of its size, completed within 1.5x of the demonstrated duration): LeRobot's
``pc_success`` is then the share of rollouts that follow, in ``lerobot-eval`` and in ``lerobot-train
--env.type=xekbc_pybullet --env_eval_freq=N``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M, card_guard
from lerobot_xekbc.kinematics.lerobot_units import card_units
from lerobot_xekbc.sim.boundary import UnitsBoundary
from lerobot_xekbc.sim.metrics import evaluation_steps, following, reference_positions
from lerobot_xekbc.sim.reference import load_reference
from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams


class XekbcPyBulletEnv(gym.Env):
    """Track the IMK reference of one dataset episode with one simulated robot."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        robot: str,
        dataset_root: str,
        episode_index: int = 0,
        substeps: int = 8,
        position_gain: float = 0.3,
        success_tolerance_m: float = 0.03,
        environment_state: bool = False,
        render_mode: str | None = "rgb_array",
        render_width: int = 160,
        render_height: int = 120,
        max_episode_steps: int | None = None,
        seed: int = 0,
        collision_guard: bool = True,
        collision_margin_m: float = DEFAULT_MARGIN_M,
    ) -> None:
        super().__init__()
        self.card = load_card(robot)
        self.reference = load_reference(Path(dataset_root), episode_index)
        names = tuple(self.card.model.joint_names)
        if tuple(self.reference.joint_names) != names:
            raise XekbcError(
                f"{dataset_root}: dataset joints {list(self.reference.joint_names)} (robot '{self.reference.robot}') "
                f"are not those of robot '{robot}' {list(names)}"
            )
        self.metadata = {**self.metadata, "render_fps": int(round(self.reference.fps))}
        self.render_mode = render_mode
        self.render_size = (int(render_width), int(render_height))
        self.tolerance = float(success_tolerance_m)
        self.environment_state = bool(environment_state)
        self._max_episode_steps = int(max_episode_steps or evaluation_steps(self.reference.steps))
        self.sim = ArmSimulation(
            self.card,
            SimParams(fps=self.reference.fps, substeps=substeps, position_gain=position_gain, seed=seed),
        )
        self.guard = (
            card_guard(self.card, collision_margin_m, self.reference.fps) if collision_guard else None
        )
        self.ref_path = reference_positions(self.reference, self.card.model)
        self._positions: list[np.ndarray] = []
        points = np.concatenate(
            [self.ref_path] + [self.card.model.joint_origins(q) for q in self.reference.states[::10]]
        )
        self._camera_target = self.sim.to_world(points).mean(axis=0)
        self._camera_eye = self.sim.camera_eye(self._camera_target, points)
        self.units = self.reference.units if self.reference.units is not None else card_units(self.card)
        self.boundary = UnitsBoundary(self.units)
        low, high = (bound.astype(np.float32) for bound in self.units.limits())
        box = gym.spaces.Box(low=low, high=high, dtype=np.float32)
        spaces = {"agent_pos": box}
        if self.environment_state:
            spaces["environment_state"] = box
        self.observation_space = gym.spaces.Dict(spaces)
        self.action_space = gym.spaces.Box(low=low, high=high, dtype=np.float32)
        self.task = "track"
        self.task_description = self.reference.task or f"follow the demonstrated motion with {robot}"
        self._step = 0
        self._max_error = 0.0
        self._q = self.reference.states[0]
        self.boundary.reset(self.reference.observed_states[0])

    def _observation(self) -> dict[str, np.ndarray]:
        q = self.boundary.observe(self._q).astype(np.float32)
        out = {"agent_pos": q}
        if self.environment_state:
            out["environment_state"] = q.copy()
        return out

    def _error(self) -> float:
        """The end-effector distance to the reference frame, and the position kept for the alignment."""
        frame = min(self._step, len(self.ref_path) - 1)
        position = self.card.model.fk(self._q).position
        self._positions.append(position)
        return float(np.linalg.norm(position - self.ref_path[frame]))

    def _follow(self) -> dict[str, Any]:
        """The rollout so far against the reference: aligned distance / path size, pace, follows."""
        track = following(np.array(self._positions), self.ref_path, self.reference.steps)
        return {"aligned_distance_normalised": track.aligned, "pace": track.pace, "follows": track.follows}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Back to the episode's first state (the seed only drives the optional initial-state noise)."""
        super().reset(seed=seed)
        if seed is not None:
            self.sim.reseed(seed)
        self.boundary.reset(self.reference.observed_states[0])
        self._q = self.sim.reset(self.reference.states[0])
        self._step = 0
        self._positions = []
        self._max_error = self._error()
        return self._observation(), {"ee_error_m": self._max_error, "is_success": False}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        """Send one target (the dataset's units) for one control period."""
        target = self.boundary.command(action)
        changed = False
        if self.guard is not None:  # a target of another size or not finite passes, for sim.step to refuse
            guarded = self.guard(self._q, self.card.model.clip(target))
            target, changed = guarded.q, guarded.changed
        self._q = self.sim.step(target)
        self._step += 1
        error = self._error()
        self._max_error = max(self._max_error, error)
        truncated = self._step >= self._max_episode_steps
        reward = float(np.exp(-error / self.tolerance))
        info = {
            "ee_error_m": error,
            "max_ee_error_m": self._max_error,
            "is_success": False,
            "guard_changed": changed,
        }
        if truncated:
            follow = self._follow()
            info |= {"is_success": follow.pop("follows"), **follow}
        return self._observation(), reward, False, truncated, info

    def render(self) -> np.ndarray:
        """The current scene from the CPU renderer, (height, width, 3) uint8."""
        width, height = self.render_size
        return self.sim.render(width, height, target=self._camera_target, eye=self._camera_eye)

    def close(self) -> None:
        """Release the PyBullet client."""
        self.sim.close()
