"""A joint target made executable before it is sent: inside the joint limits, out of the floor and of
the robot itself (the checks of :class:`~lerobot_xekbc.kinematics.collision.CollisionModel`).

Datasets already hold such motions (the trajectory solver keeps every frame clear); a policy's
targets are only clipped to the limits, so whatever sends them to a robot passes them through a
:class:`CollisionGuard` first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.card_collision import collision_model
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.collision import CollisionModel

DEFAULT_MARGIN_M = 0.005  # below the clearance the datasets' references keep (6.6 mm and more)
OVERSHOOT = 0.5  # the Gauss-Newton steps aim at (1 + OVERSHOOT) x margin, for the linearisation error
MAX_ITERATIONS = 20
MAX_STEP_RAD = 0.2  # largest joint change of one Gauss-Newton step (the linearisation's reach)
BISECTIONS = 10  # resolution of the fallback's fraction: 1 / 2**BISECTIONS of the step
# Damping (m^2) of the Gauss-Newton step: the floor rows of neighbouring links are nearly parallel and
# ask for different depths, which undamped least squares answers with huge turns of the wrist.
DAMPING = 1e-4


def damped_step(rows: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """The joint change that moves the distances with gradients ``rows`` by ``residual``, damped
    (Levenberg-Marquardt): small where the rows are nearly dependent or the joints barely move them."""
    gram = rows @ rows.T + DAMPING * np.eye(len(rows))
    return rows.T @ np.linalg.solve(gram, residual)


@dataclass(frozen=True)
class GuardedTarget:
    """What the guard sends: the target, whether it differs from the one commanded, and whether
    it keeps the margin (False only when the present configuration does not either)."""

    q: np.ndarray
    changed: bool
    clear: bool


class CollisionGuard:
    """The executable target nearest a commanded one.

    Rule: a target inside the limits that keeps ``margin`` (m) from the floor and between checked
    pairs goes out unchanged; otherwise Gauss-Newton steps on the close pairs move it, within the
    limits (and one period's travel, where that suffices), to the nearest configuration that keeps
    it, and if they fail the largest clear fraction of the step from the present configuration is
    sent (the present one itself at worst).
    """

    def __init__(
        self,
        collision: CollisionModel,
        lower: np.ndarray,
        upper: np.ndarray,
        margin: float = DEFAULT_MARGIN_M,
        max_step: np.ndarray | None = None,
    ) -> None:
        if not margin >= 0.0:
            raise ValueError(f"the guard's margin must be at least 0 m, not {margin}")
        self.collision = collision
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.margin = float(margin)
        # Per joint and control period: how far a correction may move a joint from the present
        # configuration (beyond what the command itself asks), where that is enough to clear it;
        # None: the limits only.
        self.max_step = None if max_step is None else np.asarray(max_step, float)

    def is_clear(self, q: np.ndarray) -> bool:
        """Whether ``q`` keeps the margin from the floor and between every checked pair (one query)."""
        return not self.collision.near(q, self.margin)

    def passes(self, q: np.ndarray) -> bool:
        """Whether the guard sends target ``q`` as it is: inside the limits and clear (one query)."""
        return bool(((q >= self.lower) & (q <= self.upper)).all()) and self.is_clear(q)

    def __call__(self, q_now: np.ndarray, q_target: np.ndarray) -> GuardedTarget:
        """The target to send from ``q_now`` when ``q_target`` is commanded (rad, chain order)."""
        q_now = np.asarray(q_now, float)
        commanded = np.asarray(q_target, float)
        if commanded.shape != self.lower.shape or not np.isfinite(commanded).all():
            # not a target of this robot: sent as it is, for the robot's own checks to refuse
            return GuardedTarget(commanded, False, False)
        target = np.clip(commanded, self.lower, self.upper)
        if self.is_clear(target):
            return GuardedTarget(target, not np.array_equal(target, commanded), True)
        for low, high in (self._box(q_now, target), (self.lower, self.upper)):
            pushed, clear = self._pushed_out(target, low, high)
            if clear or self.max_step is None:
                break
        if not clear and self.is_clear(np.clip(q_now, self.lower, self.upper)):
            pushed, clear = self._clear_fraction(np.clip(q_now, self.lower, self.upper), target), True
        return GuardedTarget(pushed, True, clear)

    def _box(self, q_now: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where a corrected target may lie: the limits, and with ``max_step`` no farther from
        ``q_now`` than one period's travel or the command's own distance, whichever is larger."""
        if self.max_step is None:
            return self.lower, self.upper
        low = np.maximum(self.lower, np.minimum(target, q_now - self.max_step))
        high = np.minimum(self.upper, np.maximum(target, q_now + self.max_step))
        return low, high

    def _pushed_out(self, target: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, bool]:
        """Gauss-Newton from ``target``: each step the least joint change that brings every pair
        closer than the aim to it (linearised, joints held at a bound they would cross); returns
        the last configuration and whether it keeps the margin, or the clearest one met if none does."""
        aim = (1.0 + OVERSHOOT) * self.margin
        q = target.copy()
        best, best_distance = q.copy(), -np.inf
        for _ in range(MAX_ITERATIONS + 1):
            distances, rows = self.collision.active_rows(q, aim)
            smallest = float(distances.min(initial=np.inf))
            if smallest >= self.margin and self.is_clear(q):
                return q, True
            if smallest > best_distance:
                best, best_distance = q.copy(), smallest
            free = np.ones(q.size, dtype=bool)
            step = np.zeros(q.size)
            for _ in range(q.size):
                step[:] = 0.0
                if not free.any():
                    break
                step[free] = damped_step(rows[:, free], aim - distances)
                blocked = free & (((q <= low) & (step < 0.0)) | ((q >= high) & (step > 0.0)))
                if not blocked.any():
                    break
                free &= ~blocked
            largest = np.abs(step).max(initial=0.0)
            if largest == 0.0:
                break
            if largest > MAX_STEP_RAD:
                step *= MAX_STEP_RAD / largest
            q = np.clip(q + step, low, high)
        return best, False

    def _clear_fraction(self, q_now: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The farthest configuration on the segment from a clear ``q_now`` toward ``target`` that
        is clear, by bisection (the segment may leave and re-enter the clear set; this finds a
        clear point, not necessarily the farthest)."""
        inside, outside = 0.0, 1.0
        for _ in range(BISECTIONS):
            middle = 0.5 * (inside + outside)
            if self.is_clear(q_now + middle * (target - q_now)):
                inside = middle
            else:
                outside = middle
        return q_now + inside * (target - q_now)


def card_guard(
    card: RobotCard, margin: float = DEFAULT_MARGIN_M, fps: float | None = None
) -> CollisionGuard | None:
    """The guard of a card's robot (its collision model, floor and joint limits; with ``fps``, a
    correction's reach per control period at the speed limits), or None where the card has no
    collision geometry (the human arm models)."""
    collision = collision_model(card)
    if collision is None or not collision.num_pairs:
        return None
    model = card.model
    max_step = None
    if fps is not None:
        velocity = np.asarray(model.velocity_limit, float)
        max_step = np.where(np.isfinite(velocity) & (velocity > 0), velocity / fps, np.inf)
    return CollisionGuard(collision, model.lower, model.upper, margin, max_step)
