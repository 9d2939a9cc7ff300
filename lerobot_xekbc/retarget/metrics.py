"""How well a reconstructed motion keeps the demonstrated path and joint angles."""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.kinematics.shape import similarity_shape_error

__all__ = [
    "joint_error",
    "largest_step",
    "limit_violations",
    "path_rmse",
    "peak_speed_ratio",
    "shape_error",
    "speed_ratios",
    "similarity_shape_error",
]


def shape_error(path: np.ndarray, reference: np.ndarray) -> float:
    """RMS distance between ``path`` and ``reference`` after the best translation and uniform
    scale of ``path``, divided by the RMS radius of ``reference`` (0 = same shape, 1 = no shape)."""
    path, reference = np.asarray(path, float), np.asarray(reference, float)
    P = path - path.mean(axis=0)
    H = reference - reference.mean(axis=0)
    size = float(np.sqrt((H**2).sum(axis=1).mean()))
    if size < 1e-12:
        return 0.0
    spread = float((P**2).sum())
    scale = max(float((P * H).sum()) / spread, 0.0) if spread > 1e-18 else 0.0
    return float(np.sqrt(((scale * P - H) ** 2).sum(axis=1).mean()) / size)


def joint_error(q: np.ndarray, q_target: np.ndarray, mask: np.ndarray) -> float:
    """RMS (rad) over frames of the corresponding joints' distance to the joint target."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return 0.0
    return float(np.sqrt(((np.asarray(q)[:, mask] - np.asarray(q_target)[:, mask]) ** 2).mean()))


def limit_violations(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, tolerance: float = 1e-9) -> int:
    """Number of (frame, joint) entries outside the joint limits."""
    q = np.asarray(q)
    return int(((q < lower - tolerance) | (q > upper + tolerance)).sum())


def path_rmse(path: np.ndarray, reference: np.ndarray) -> float:
    """RMS distance (m) between two paths frame by frame, without any alignment."""
    return float(np.sqrt(((np.asarray(path) - np.asarray(reference)) ** 2).sum(axis=1).mean()))


def speed_ratios(q: np.ndarray, velocity_limit: np.ndarray, fps: float) -> np.ndarray:
    """Each joint's speed between consecutive frames over its limit, (T - 1, n) (1 = at it)."""
    return np.abs(np.diff(np.asarray(q, float), axis=0)) * fps / np.asarray(velocity_limit, float)


def acceleration_ratios(q: np.ndarray, acceleration_limit: np.ndarray, fps: float) -> np.ndarray:
    """Each joint's acceleration (second difference times fps^2) over its limit, (T - 2, n)."""
    return np.abs(np.diff(np.asarray(q, float), n=2, axis=0)) * fps**2 / np.asarray(acceleration_limit, float)


def peak_acceleration_ratio(q: np.ndarray, acceleration_limit: np.ndarray, fps: float) -> float:
    """The largest joint acceleration as a fraction of that joint's limit (1 = at it)."""
    return float(acceleration_ratios(q, acceleration_limit, fps).max()) if len(q) > 2 else 0.0


def peak_speed_ratio(q: np.ndarray, velocity_limit: np.ndarray, fps: float) -> float:
    """The largest joint speed over the trajectory as a fraction of that joint's limit (1 = at it)."""
    return float(speed_ratios(q, velocity_limit, fps).max()) if len(q) > 1 else 0.0


def largest_step(q: np.ndarray) -> float:
    """The largest change of one joint between two frames (rad)."""
    q = np.asarray(q, float)
    return float(np.abs(np.diff(q, axis=0)).max()) if len(q) > 1 else 0.0
