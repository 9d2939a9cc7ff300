"""The post-processor step that keeps ``xekbc_ibc``'s absolute joint targets executable: inside the
joint limits, out of the floor and of the robot itself, through the robot card's collision guard.
Registered with LeRobot, so a checkpoint's processor files name it and LeRobot rebuilds it on load.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import AbsoluteActionsProcessorStep, ProcessorStepRegistry
from torch import Tensor

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M, CollisionGuard, GuardedTarget, card_guard
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits, card_units

# How far inside the limits (rad) and beyond the margin (m) a target is pushed again when rounding it
# to the action's dtype in the dataset's units (float32 degrees: ~3e-7 rad) left it outside them.
ROUNDING_SLACK_RAD = 1e-5
ROUNDING_SLACK_M = 1e-5


class CollisionGuardError(XekbcError, ValueError):
    """The collision guard step cannot guard these targets (no state, or another robot's size)."""


@ProcessorStepRegistry.register("xekbc_collision_guard")
@dataclass
class CollisionGuardStep(AbsoluteActionsProcessorStep):
    """Each absolute target of ``xekbc_joint_target`` through the robot card's ``CollisionGuard``:
    inside the joint limits and ``margin`` (m) from the floor and between the robot's own links, so
    that a policy run on a LeRobot follower (``lerobot-rollout``) sends no target into either.

    Targets and the state LeRobot's relative-action step of the pre-processor cached (``relative_step``,
    rewired by LeRobot on load, as for ``JointTargetStep``) are in the dataset's units, those of a
    dataset built for ``robot`` (``card_units``: an SO-101's degrees and gripper, or rad); they go to
    chain angles and back through that one conversion, and the gripper entry, which has no chain joint,
    passes untouched. Each row of a batch is guarded from its own state (a (B, T, A) chunk: each target
    from the one before it). A row the guard leaves unchanged goes out bit for bit (one collision
    query); a changed one is rounded to the action's dtype and checked again, so that it stays clear
    and inside the limits in the dataset's units: another guard with the same card and margin
    downstream (``run_rollout``, ``XekbcSim.send_action``, the ``lerobot-eval`` env) passes it bit for
    bit too.

    Only JSON is saved (``get_config``); the guard is built from the card on first use (seconds for a
    mesh-based card, once per process) and is None, the step a no-op, for a card without collision
    geometry. ``active`` False turns it off in a saved pipeline (LeRobot's own ``enabled``, the
    absolute conversion, stays off: the target is absolute already). One robot only: a
    cross-embodiment policy's rows are the shared vector of several robots, which gets no such step.
    """

    robot: str = ""
    margin: float = DEFAULT_MARGIN_M
    fps: float | None = None
    active: bool = True
    _guard: CollisionGuard | None = field(default=None, init=False, repr=False)
    _strict: CollisionGuard | None = field(default=None, init=False, repr=False)
    _units: DatasetUnits | None = field(default=None, init=False, repr=False)
    _built: bool = field(default=False, init=False, repr=False)

    def guard(self) -> CollisionGuard | None:
        """The card's guard (built on first use), None for a card without collision geometry."""
        if not self._built:
            from lerobot_xekbc.kinematics.cards import load_card

            card = load_card(self.robot)
            self._units = card_units(card)
            self._guard = card_guard(card, self.margin, self.fps)
            if self._guard is not None:
                lower, upper = self._guard.lower + ROUNDING_SLACK_RAD, self._guard.upper - ROUNDING_SLACK_RAD
                with np.errstate(invalid="ignore"):  # unbounded joints: no middle, never needed
                    middle = 0.5 * (self._guard.lower + self._guard.upper)
                self._strict = CollisionGuard(
                    self._guard.collision,
                    np.where(lower <= upper, lower, middle),
                    np.where(lower <= upper, upper, middle),
                    self.margin + ROUNDING_SLACK_M,
                    self._guard.max_step,
                )
            self._built = True
        return self._guard

    def reset(self) -> None:
        """A new episode (LeRobot's rollout resets the processors before it): the guard is built
        now, not on the episode's first action, which would then wait seconds for a mesh-based card."""
        super().reset()
        if self.active and self.robot:
            self.guard()

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        if action is None or not self.active or self.guard() is None:
            return transition
        state = self.relative_step.get_cached_state() if self.relative_step is not None else None
        if state is None:
            raise CollisionGuardError(
                "xekbc_collision_guard: no state cached by the pre-processor; run it on the observation first"
            )
        guarded = self.guarded(action, state)
        return transition if guarded is action else {**transition, TransitionKey.ACTION: guarded}

    def guarded(self, action: Tensor, state: Tensor) -> Tensor:
        """``action`` ((A,), (B, A) or (B, T, A), dataset units) with every target guarded from
        ``state`` ((A,) or (B, A)); ``action`` itself when the guard changes none of them."""
        guard, units = self.guard(), self._units
        if guard is None or units is None:
            return action
        size = units.size
        if action.shape[-1] != size or state.shape[-1] != size:
            raise CollisionGuardError(
                f"xekbc_collision_guard: robot '{self.robot}' takes {size} entries {list(units.names)}; got an "
                f"action of shape {tuple(action.shape)} and a state of shape {tuple(state.shape)}"
            )
        targets = action.detach().to("cpu", torch.float64).numpy()
        chunks = targets.reshape(-1, 1, size) if action.ndim < 3 else targets
        starts: np.ndarray | None = None
        out: np.ndarray | None = None
        for b, chunk in enumerate(chunks):
            q_now: np.ndarray | None = None
            for t, row in enumerate(chunk):
                target = units.to_chain(row)
                if guard.passes(target):  # the guard's own first check, without its bookkeeping
                    q_now = target
                    continue
                if q_now is None:
                    if starts is None:
                        starts = state.detach().to("cpu", torch.float64).numpy().reshape(-1, size)
                        if len(starts) != len(chunks):
                            raise CollisionGuardError(
                                f"xekbc_collision_guard: {len(chunks)} rows of actions for {len(starts)} "
                                "cached states"
                            )
                    q_now = units.to_chain(starts[b])
                if not (np.isfinite(target).all() and np.isfinite(q_now).all()):
                    break  # left for the robot's own checks, which refuse it
                result = guard(q_now, target)
                if result.changed:
                    if out is None:
                        out = chunks.copy()
                    out[b, t] = self._rounded(row, result, q_now, target, action.dtype)
                q_now = result.q
        if out is None:
            return action
        return torch.as_tensor(out.reshape(action.shape)).to(device=action.device, dtype=action.dtype)

    def _rounded(
        self,
        row: np.ndarray,
        result: GuardedTarget,
        q_now: np.ndarray,
        target: np.ndarray,
        dtype: torch.dtype,
    ) -> np.ndarray:
        """The guarded chain target ``result`` as dataset values in ``dtype`` (the gripper entry
        kept), guarded again inside slightly tighter bounds when the rounding left it outside them."""
        units, guard = self._units, self._guard
        assert units is not None and guard is not None and self._strict is not None
        values = self._values(row, result.q, dtype)
        if not result.clear or self._executable(values):
            return values
        again = self._strict(q_now, target)
        stricter = self._values(row, again.q, dtype)
        return stricter if self._executable(stricter) else values

    def _values(self, row: np.ndarray, q: np.ndarray, dtype: torch.dtype) -> np.ndarray:
        """``row`` with its chain joints' entries set to ``q``, rounded to ``dtype``."""
        units = self._units
        assert units is not None
        values = row.copy()
        columns = units.arm_columns
        values[columns] = units.from_chain(q)[columns]
        return torch.as_tensor(values).to(dtype).to(torch.float64).numpy()

    def _executable(self, values: np.ndarray) -> bool:
        """Whether dataset values, converted to chain angles as a robot does, are inside the limits
        and clear (what a downstream guard sends unchanged)."""
        units, guard = self._units, self._guard
        assert units is not None and guard is not None
        return guard.passes(units.to_chain(values))

    def get_config(self) -> dict[str, Any]:
        return {"robot": self.robot, "margin": self.margin, "fps": self.fps, "active": self.active}
