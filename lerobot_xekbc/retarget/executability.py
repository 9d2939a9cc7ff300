"""Whether a robot can execute a reconstructed motion: position and speed limits, self-collision, floor.

Each check names its first offending frame and joint (or link pair), so that a dataset that would
ask the robot for something it cannot do is refused with a message a user can act on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.retarget.metrics import acceleration_ratios, speed_ratios
from lerobot_xekbc.retarget.result import RetargetResult

SPEED_TOLERANCE = 1e-6  # relative: a joint at exactly its speed limit is executable


@dataclass(frozen=True)
class Infeasibility:
    """One way a motion breaks what the robot can do, at its first frame."""

    check: str  # "position limit", "speed limit", "acceleration limit", "self-collision", "floor"
    frame: int
    frames: int  # how many frames break it
    detail: str

    def __str__(self) -> str:
        return f"{self.check} on {self.frames} frame(s), first at frame {self.frame}: {self.detail}"


def infeasibilities(result: RetargetResult, method: str) -> list[Infeasibility]:
    """Every check the ``method`` reconstruction of ``result`` fails (empty: executable)."""
    rec = result.method(method)
    q = np.asarray(rec.q, float)
    names = result.joint_names
    out: list[Infeasibility] = []
    outside = (q < result.lower - 1e-9) | (q > result.upper + 1e-9)
    if outside.any():
        t, j = np.argwhere(outside)[0]
        bound = result.lower[j] if q[t, j] < result.lower[j] else result.upper[j]
        out.append(
            Infeasibility(
                "position limit",
                int(t),
                int(outside.any(axis=1).sum()),
                f"{names[j]} at {q[t, j]:.4f} rad, limit {bound:.4f}",
            )
        )
    if result.velocity_limit is not None and len(q) > 1:
        ratio = speed_ratios(q, result.velocity_limit, result.fps)
        out += _over_limit("speed limit", ratio, names, result.velocity_limit, "rad/s")
    if result.acceleration_limit is not None and len(q) > 2:
        ratio = acceleration_ratios(q, result.acceleration_limit, result.fps)
        out += _over_limit("acceleration limit", ratio, names, result.acceleration_limit, "rad/s^2")
    for check, distances in (("self-collision", rec.self_distance), ("floor", rec.floor_distance)):
        if distances is None:
            continue
        hit = np.asarray(distances) < 0.0
        if hit.any():
            t = int(np.argmax(hit))
            out.append(
                Infeasibility(
                    check, t, int(hit.sum()), f"penetration {-float(np.asarray(distances)[t]) * 1000:.1f} mm"
                )
            )
    return out


def _over_limit(
    check: str, ratio: np.ndarray, names: tuple[str, ...], limit: np.ndarray, unit: str
) -> list[Infeasibility]:
    """The rate check failed where ``ratio`` (rate over limit, one row per frame from frame 1) exceeds
    1, at its first frame and joint; empty where it holds."""
    over = ratio > 1.0 + SPEED_TOLERANCE
    if not over.any():
        return []
    t, j = np.argwhere(over)[0]
    detail = f"{names[j]} at {ratio[t, j]:.2f}x its limit of {limit[j]:g} {unit} (peak {ratio.max():.2f}x)"
    return [Infeasibility(check, int(t) + 1, int(over.any(axis=1).sum()), detail)]
