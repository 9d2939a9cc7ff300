"""How closely a rollout follows its episode's IMK reference (end effector, joints, speed, time)."""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.retarget.metrics import path_rmse, shape_error
from lerobot_xekbc.sim.reference import Reference
from lerobot_xekbc.sim.rollout import Rollout

PROGRESS_FRACTION = 0.9
PAIRWISE_FRAMES = 1000  # longer paths are subsampled for path_distance and aligned_distance
FOLLOW_FRACTION = 0.25  # `follows`: aligned distance within this fraction of the reference path size


def reference_positions(reference: Reference, model: RobotModel) -> np.ndarray:
    """The reference end-effector path over the rollout's T + 1 frames (x_IMK, then FK of the last action)."""
    if reference.positions is None:
        return np.array([model.fk(q).position for q in reference.q])
    return np.concatenate((reference.positions, model.fk(reference.actions[-1]).position[None]), axis=0)


def path_size(path: np.ndarray) -> float:
    """RMS distance of a path's points from their mean (m): the normaliser of shape_error."""
    path = np.asarray(path, float)
    return float(np.sqrt(((path - path.mean(axis=0)) ** 2).sum(axis=1).mean()))


def _evenly(path: np.ndarray, most: int = PAIRWISE_FRAMES) -> np.ndarray:
    """At most ``most`` frames of a path, evenly spaced in time and keeping both ends: the pairwise
    measures below cost frames x frames in memory and time."""
    path = np.asarray(path, float)
    if len(path) <= most:
        return path
    return path[np.round(np.linspace(0, len(path) - 1, most)).astype(int)]


def _pairwise(path: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(n, m) distances between every frame of ``path`` and of ``reference``, both subsampled."""
    path, reference = _evenly(path), _evenly(reference)
    return np.linalg.norm(path[:, None, :] - reference[None, :, :], axis=2)


def path_distance(path: np.ndarray, reference: np.ndarray) -> float:
    """Time-free distance between two paths (m): the mean of each point's distance to the nearest
    point of the other path, averaged over both directions (chamfer). Small when a rollout traces
    the reference path even if it runs ahead of or behind it, which EE RMSE counts as error."""
    distances = _pairwise(path, reference)
    return float((distances.min(axis=1).mean() + distances.min(axis=0).mean()) / 2)


def aligned_distance(path: np.ndarray, reference: np.ndarray) -> float:
    """Dynamic time warping distance (m): the mean point distance over the best monotone alignment
    of the two paths, first frame with first and last with last. Small for a rollout that traces the
    reference in order at its own pace; large for one that stalls, turns back or stops short, which
    the time-free ``path_distance`` misses."""
    cost = _pairwise(path, reference)
    n, m = cost.shape
    total = np.full((n + 1, m + 1), np.inf)
    total[0, 0] = 0.0
    for i in range(1, n + 1):
        above, here, row = total[i - 1], total[i], cost[i - 1]
        from_above = np.minimum(above[:-1], above[1:]) + row
        for j in range(1, m + 1):  # the left neighbour is this row's own result, hence the loop
            here[j] = min(from_above[j - 1], here[j - 1] + row[j - 1])
    cells, i, j = 1, n, m
    while (i, j) != (1, 1):  # walk the alignment back to count its cells
        moves = (total[i - 1, j - 1], total[i - 1, j], total[i, j - 1])
        step = int(np.argmin(moves))
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
        cells += 1
    return float(total[n, m] / cells)


def _arc_length(path: np.ndarray) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))))


def completion_step(path: np.ndarray, reference: np.ndarray, tolerance: float) -> int | None:
    """First frame where ``path`` is within ``tolerance`` of the reference's end point after covering
    90 % of the reference's length (closed paths start at their end point), else None."""
    travelled = _arc_length(path)
    needed = PROGRESS_FRACTION * _arc_length(reference)[-1]
    near = np.linalg.norm(path - reference[-1], axis=1) <= tolerance
    hits = np.flatnonzero(near & (travelled >= needed))
    return int(hits[0]) if hits.size else None


def rollout_metrics(rollout: Rollout, reference: Reference, model: RobotModel, tolerance: float) -> dict:
    """Every tracking figure of one rollout against its reference (units in the key names)."""
    ref_path = reference_positions(reference, model)
    ref_q = reference.q
    errors = np.linalg.norm(rollout.positions - ref_path, axis=1)
    size = path_size(ref_path)
    ee_rmse = path_rmse(rollout.positions, ref_path)
    velocity_limit = np.asarray(model.velocity_limit, float)
    reference_speed = np.abs(np.diff(ref_q, axis=0)).max(axis=0) * reference.fps
    done = completion_step(rollout.positions, ref_path, tolerance)
    aligned = aligned_distance(rollout.positions, ref_path)
    steps = rollout.steps
    return {
        "robot": model.name,
        "controller": rollout.controller,
        "episode": reference.episode,
        "steps": steps,
        "fps": rollout.fps,
        "duration_s": steps / rollout.fps,
        "ee_rmse_m": ee_rmse,
        "ee_rmse_normalised": ee_rmse / size if size > 0 else 0.0,
        "ee_max_error_m": float(errors.max()),
        "ee_final_error_m": float(errors[-1]),
        "reference_path_size_m": size,
        "shape_error": shape_error(rollout.positions, ref_path),
        "path_distance_m": path_distance(rollout.positions, ref_path),
        "aligned_distance_m": aligned,
        "aligned_distance_normalised": aligned / size if size > 0 else 0.0,
        "follows": bool(aligned <= FOLLOW_FRACTION * size),
        "joint_rmse": float(np.sqrt(((rollout.q - ref_q) ** 2).mean())),
        "joint_rmse_per_joint": dict(
            zip(model.joint_names, np.sqrt(((rollout.q - ref_q) ** 2).mean(axis=0)).tolist(), strict=True)
        ),
        "peak_joint_speed": dict(zip(model.joint_names, rollout.peak_speed.tolist(), strict=True)),
        "peak_joint_speed_ratio": float((rollout.peak_speed / velocity_limit).max()),
        "reference_peak_joint_speed_ratio": float((reference_speed / velocity_limit).max()),
        "tolerance_m": tolerance,
        "success": bool(errors.max() <= tolerance),
        "completed": done is not None,
        "time_to_complete_steps": steps if done is None else done,
        "time_to_complete_s": (steps if done is None else done) / rollout.fps,
    }
