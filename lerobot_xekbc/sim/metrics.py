"""How closely a rollout follows its episode's IMK reference (end effector, joints, speed, time), and
whether the targets it sent stay out of the floor and of the robot itself."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.collision import CollisionModel
from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.retarget.metrics import path_rmse, shape_error
from lerobot_xekbc.sim.reference import Reference
from lerobot_xekbc.sim.rollout import Rollout

PAIRWISE_FRAMES = 1000  # longer paths are subsampled for path_distance and aligned_distance
FOLLOW_FRACTION = 0.25  # `follows`: aligned distance within this fraction of the reference path size
# `follows`: and the path completed between 1 / PACE_FACTOR and PACE_FACTOR times the demonstration's
# duration; rollouts run a step longer than PACE_FACTOR times the episode (``evaluation_steps``), so
# that a slower one can still complete and one that has not completed by then does not follow.
PACE_FACTOR = 1.5


def evaluation_steps(reference_steps: int) -> int:
    """Control steps of an evaluation rollout of an episode of ``reference_steps``."""
    return math.ceil(PACE_FACTOR * reference_steps) + 1


def follows(aligned_normalised: float, pace: float) -> bool:
    """Whether a rollout follows its reference: it traces the path in order (aligned distance within
    ``FOLLOW_FRACTION`` of the path size) and completes it at the demonstration's pace within
    ``PACE_FACTOR`` either way (``pace``: time to complete over the episode's duration)."""
    return aligned_normalised <= FOLLOW_FRACTION and 1.0 / PACE_FACTOR <= pace <= PACE_FACTOR


def reference_positions(reference: Reference, model: RobotModel) -> np.ndarray:
    """The reference end-effector path over the rollout's T + 1 frames (x_IMK, then FK of the last action)."""
    if reference.positions is None:
        return np.array([model.fk(q).position for q in reference.q])
    return np.concatenate((reference.positions, model.fk(reference.actions[-1]).position[None]), axis=0)


def path_size(path: np.ndarray) -> float:
    """RMS distance of a path's points from their mean (m): the normaliser of shape_error."""
    path = np.asarray(path, float)
    return float(np.sqrt(((path - path.mean(axis=0)) ** 2).sum(axis=1).mean()))


def _evenly(path: np.ndarray, most: int = PAIRWISE_FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """At most ``most`` frames of a path, evenly spaced in time and keeping both ends, and their
    indices: the pairwise measures below cost frames x frames in memory and time."""
    path = np.asarray(path, float)
    if len(path) <= most:
        return path, np.arange(len(path))
    index = np.round(np.linspace(0, len(path) - 1, most)).astype(int)
    return path[index], index


def _pairwise(path: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, m) distances between every frame of ``path`` and of ``reference``, both subsampled, and
    the frames of ``path`` the n rows stand for."""
    (path, rows), (reference, _) = _evenly(path), _evenly(reference)
    return np.linalg.norm(path[:, None, :] - reference[None, :, :], axis=2), rows


def path_distance(path: np.ndarray, reference: np.ndarray) -> float:
    """Time-free distance between two paths (m): the mean of each point's distance to the nearest
    point of the other path, averaged over both directions (chamfer). Small when a rollout traces
    the reference path even if it runs ahead of or behind it, which EE RMSE counts as error."""
    distances, _ = _pairwise(path, reference)
    return float((distances.min(axis=1).mean() + distances.min(axis=0).mean()) / 2)


def _warping(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dynamic time warping over a (n, m) cost: for every i, the least total cost of a monotone
    alignment of rows 0..i with all m columns (first with first, row i with the last column), and
    the number of cells on it; evaluated one anti-diagonal at a time."""
    n, m = cost.shape
    total = np.full((n + 1, m + 1), np.inf)
    cells = np.zeros((n + 1, m + 1), dtype=np.int64)
    total[0, 0] = 0.0
    for diagonal in range(2, n + m + 1):
        i = np.arange(max(1, diagonal - m), min(n, diagonal - 1) + 1)
        j = diagonal - i
        before = np.stack((total[i - 1, j - 1], total[i - 1, j], total[i, j - 1]))
        step = np.argmin(before, axis=0)  # ties: the diagonal first, then from above
        total[i, j] = before[step, np.arange(len(i))] + cost[i - 1, j - 1]
        counted = np.stack((cells[i - 1, j - 1], cells[i - 1, j], cells[i, j - 1]))
        cells[i, j] = counted[step, np.arange(len(i))] + 1
    return total[1:, m], cells[1:, m]


@dataclass(frozen=True)
class Alignment:
    """A rollout's path aligned in order with its reference's."""

    distance_m: float  # mean point distance over the best monotone alignment
    end_frame: int  # the rollout frame aligned with the reference's last: where it completed the path


def aligned_distance(path: np.ndarray, reference: np.ndarray) -> float:
    """Dynamic time warping distance (m): the mean point distance over the best monotone alignment
    of the two paths, first frame with first and last with last. Small for a rollout that traces the
    reference in order at its own pace; large for one that stalls, turns back or stops short, which
    the time-free ``path_distance`` misses."""
    total, cells = _warping(_pairwise(path, reference)[0])
    return float(total[-1] / cells[-1])


def completion(path: np.ndarray, reference: np.ndarray) -> Alignment:
    """The aligned distance with an open end: the path's first frames whose alignment with the whole
    reference costs least in total, and the frame where they end. A rollout given more time than the
    demonstration is thus measured up to where it completed the reference's path (frames after it,
    held at the end or going round again, only add cost), and the frame says how long it took."""
    cost, rows = _pairwise(path, reference)
    total, cells = _warping(cost)
    best = int(np.argmin(total))
    return Alignment(float(total[best] / cells[best]), int(rows[best]))


@dataclass(frozen=True)
class Following:
    """How a rollout's path follows its reference's: the open-end alignment in units of the path size
    and of the demonstrated duration."""

    alignment: Alignment
    aligned: float  # aligned distance / reference path size
    pace: float  # frame where the path was completed / the episode's steps

    @property
    def follows(self) -> bool:
        """Within ``FOLLOW_FRACTION`` of the path and ``PACE_FACTOR`` of the pace (``follows``)."""
        return follows(self.aligned, self.pace)

    @property
    def completed(self) -> bool:
        """The path traced within ``FOLLOW_FRACTION`` and ended no later than ``PACE_FACTOR`` allows."""
        return self.aligned <= FOLLOW_FRACTION and self.pace <= PACE_FACTOR


def following(path: np.ndarray, reference: np.ndarray, reference_steps: int) -> Following:
    """``completion`` of ``path`` against ``reference`` (an episode of ``reference_steps``), normalised."""
    done = completion(path, reference)
    size = path_size(reference)
    aligned = done.distance_m / size if size > 0 else 0.0
    pace = done.end_frame / reference_steps if reference_steps else 1.0
    return Following(done, aligned, pace)


def peak_target_ratios(rollout: Rollout, velocity_limit: np.ndarray) -> tuple[float, float]:
    """(speed, step): the targets' largest speed (consecutive targets' difference over the control
    period), and their largest distance from the joint's present angle over what it travels in one
    period, each over the joint's speed limit. A speed above 1 asks for motion faster than the robot
    can make (a policy run at another rate than trained, a step too large); a step above 1 with a
    speed within 1 is the arm lagging behind targets it can follow."""
    if rollout.steps == 0:
        return 0.0, 0.0
    limit = np.asarray(velocity_limit, float)
    previous = np.vstack((rollout.q[:1], rollout.targets[:-1]))  # the first target moves from the start
    speed = np.abs(rollout.targets - previous) * rollout.fps / limit
    step = np.abs(rollout.targets - rollout.q[:-1]) * rollout.fps / limit
    return float(speed.max()), float(step.max())


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def target_clearance(rollout: Rollout, collision: CollisionModel) -> dict:
    """Whether the targets a rollout sent, and those its controller commanded before the collision
    guard, are ones the robot can execute: frames into the floor or into itself, the smallest
    distance of any checked pair (m; None without pairs), and how many targets the guard changed."""
    sent = collision.clearance(rollout.targets)
    commanded = sent if rollout.commanded is None else collision.clearance(rollout.commanded)
    return {
        "collision_guard": rollout.guarded is not None,
        "guard_changed_targets": 0 if rollout.guarded is None else int(rollout.guarded.sum()),
        "target_floor_frames": sent.floor_frames,
        "target_self_collision_frames": sent.self_collision_frames,
        "target_min_clearance_m": _finite_or_none(sent.min_clearance),
        "commanded_floor_frames": commanded.floor_frames,
        "commanded_self_collision_frames": commanded.self_collision_frames,
        "commanded_min_clearance_m": _finite_or_none(commanded.min_clearance),
    }


def rollout_metrics(
    rollout: Rollout,
    reference: Reference,
    model: RobotModel,
    tolerance: float,
    collision: CollisionModel | None = None,
) -> dict:
    """Every tracking figure of one rollout against its reference (units in the key names), and
    with ``collision`` the clearance of its targets (``target_clearance``).

    The frame-by-frame figures (EE and joint RMSE, success) compare the episode's T + 1 frames; the
    alignment (``aligned_distance_*``, ``pace``, ``follows``) takes the whole rollout, which may run
    longer than the episode (``evaluation_steps``), up to where it completed the path."""
    ref_path = reference_positions(reference, model)
    ref_q = reference.q
    on_time = slice(0, min(len(ref_q), len(rollout.q)))
    positions, q = rollout.positions[on_time], rollout.q[on_time]
    ref_path_on_time, ref_q_on_time = ref_path[on_time], ref_q[on_time]
    errors = np.linalg.norm(positions - ref_path_on_time, axis=1)
    size = path_size(ref_path)
    ee_rmse = path_rmse(positions, ref_path_on_time)
    velocity_limit = np.asarray(model.velocity_limit, float)
    reference_speed = np.abs(np.diff(ref_q, axis=0)).max(axis=0) * reference.fps
    track = following(rollout.positions, ref_path, reference.steps)
    done = track.alignment
    joint_error = q - ref_q_on_time
    target_speed, target_step = peak_target_ratios(rollout, velocity_limit)
    clearance = {} if collision is None or not rollout.steps else target_clearance(rollout, collision)
    return {
        "robot": model.name,
        "controller": rollout.controller,
        "episode": reference.episode,
        "steps": rollout.steps,
        "reference_steps": reference.steps,
        "fps": rollout.fps,
        "duration_s": rollout.steps / rollout.fps,
        "ee_rmse_m": ee_rmse,
        "ee_rmse_normalised": ee_rmse / size if size > 0 else 0.0,
        "ee_max_error_m": float(errors.max()),
        "ee_final_error_m": float(np.linalg.norm(rollout.positions[done.end_frame] - ref_path[-1])),
        "reference_path_size_m": size,
        "shape_error": shape_error(positions, ref_path_on_time),
        "path_distance_m": path_distance(rollout.positions[: done.end_frame + 1], ref_path),
        "aligned_distance_m": done.distance_m,
        "aligned_distance_normalised": track.aligned,
        "pace": track.pace,
        "follows": track.follows,
        "joint_rmse": float(np.sqrt((joint_error**2).mean())),
        "joint_rmse_per_joint": dict(
            zip(model.joint_names, np.sqrt((joint_error**2).mean(axis=0)).tolist(), strict=True)
        ),
        "peak_joint_speed": dict(zip(model.joint_names, rollout.peak_speed.tolist(), strict=True)),
        "peak_joint_speed_ratio": float((rollout.peak_speed / velocity_limit).max()),
        "reference_peak_joint_speed_ratio": float((reference_speed / velocity_limit).max()),
        "peak_target_speed_ratio": target_speed,
        "peak_target_step_ratio": target_step,
        "tolerance_m": tolerance,
        "success": bool(errors.max() <= tolerance),
        "completed": track.completed,
        "time_to_complete_steps": done.end_frame,
        "time_to_complete_s": done.end_frame / rollout.fps,
        **clearance,
    }
