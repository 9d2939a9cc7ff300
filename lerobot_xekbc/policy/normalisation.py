"""The statistics ``xekbc_ibc`` normalises with, where they come from, and the normaliser itself.

The policy's state is s_t = (q_t, q_t - q_(t-1)) and its action the joint step a_t = q_(t+1) - q_t:
q maps to [-1, 1] over its range, the velocity by its largest magnitude, the step to [-1, 1] over
its range plus ``bound_margin`` each side. The step range widens by three standard deviations of the
training state noise to hold the steps back from perturbed states. The result is clipped to the
robot's joint limits when the dataset states them, and each tick's step to its speed limits over the
dataset's frame rate (what the robot can travel in one control period at the rate it was trained at).

Everything here is in the dataset's own units (``lerobot_xekbc.kinematics.lerobot_units.DatasetUnits``,
read from ``meta/xekbc.json``): radians for a dataset of URDF joint angles, LeRobot's motor values for
one built for a card with a ``[lerobot]`` table (the SO-101's degrees and its 0..100 gripper). The
joint limits are converted into those units, and the state noise, stated in rad, is converted per
entry (``state_noise``).

A cross-embodiment dataset (``xekbc build-dataset --merge``) gets a row per robot (``fit_per_robot``),
from that robot's frames and limits; a robot outside its set gets one from its own dataset
(``fit_placed_robot``).

Sources, in order: the dataset's LeRobot statistics (``stats.json``: ``observation.state``, and, when
the dataset has them, the features ``xekbc.joint_step`` and ``xekbc.joint_velocity``); otherwise the
step and velocity ranges of a local dataset's frames, read once through ``lerobot_xekbc.datasets``;
otherwise (a streamed dataset without those statistics) an estimate from the joint speed limits.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import Tensor

from lerobot_xekbc.datasets import ACTION, PROVENANCE_FILE, STATE, DatasetInfo, read_frames, read_provenance
from lerobot_xekbc.datasets.reader import PLACED_KEY, ROBOT_ID, merged_robots
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits, dataset_units

if TYPE_CHECKING:
    from lerobot_xekbc.datasets.placement import PlacedRobot

logger = logging.getLogger(__name__)
STEP_STATS = "xekbc.joint_step"  # statistics of a_t = action - observation.state, when a dataset has them
VELOCITY_STATS = "xekbc.joint_velocity"  # statistics of q_t - q_(t-1) within an episode
NOISE_BOUND_SIGMAS = 3.0
ESTIMATED_STEP_SHARE = 0.1  # of the state range, when neither frames nor speed limits are known


class StatisticsError(XekbcError, ValueError):
    """The dataset statistics cannot give the policy's normalisation."""


@dataclass(frozen=True)
class JointStepStatistics:
    """Per-entry float32 tensors (A,), in the dataset's units: normalisation ranges, the robot's
    joint limits, and ``step_limit``, the largest step one frame may take (its speed limit over the
    dataset's fps; infinite where unknown)."""

    state_low: Tensor
    state_high: Tensor
    velocity_scale: Tensor
    step_low: Tensor
    step_high: Tensor
    step_mean: Tensor
    joint_lower: Tensor
    joint_upper: Tensor
    step_limit: Tensor

    def state_dict(self) -> dict[str, Tensor]:
        """The tensors by field name (what the processor steps save)."""
        return {f.name: getattr(self, f.name).detach().cpu() for f in fields(self)}

    @classmethod
    def from_state_dict(cls, state: dict[str, Tensor]) -> JointStepStatistics:
        """Back from ``state_dict``; refuses a dictionary without every field (a checkpoint saved
        before ``step_limit`` existed gets an infinite one: its steps are clipped by position only)."""
        if "step_limit" not in state and "joint_upper" in state:
            state = {**state, "step_limit": torch.full_like(torch.as_tensor(state["joint_upper"]), torch.inf)}
        missing = [f.name for f in fields(cls) if f.name not in state]
        if missing:
            raise StatisticsError(f"xekbc_ibc statistics lack {', '.join(missing)}")
        return cls(**{f.name: torch.as_tensor(state[f.name], dtype=torch.float32) for f in fields(cls)})

    def to(self, device: torch.device | str) -> JointStepStatistics:
        """The same statistics on ``device``."""
        return JointStepStatistics(**{f.name: getattr(self, f.name).to(device) for f in fields(self)})

    @property
    def robots(self) -> int:
        """How many robots the statistics hold a row each for (a cross-embodiment dataset's, in the
        order of their ``xekbc.robot_id``), or 0 for one robot's (A,) statistics."""
        return int(self.state_low.shape[0]) if self.state_low.ndim == 2 else 0

    def of_robots(self, rows: Tensor) -> JointStepStatistics:
        """Each frame's robot's statistics (B, A), from per-robot statistics (K, A) and the frames'
        robot indices (B,)."""
        return JointStepStatistics(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})

    def with_row(self, row: JointStepStatistics) -> JointStepStatistics:
        """Per-robot statistics (K + 1, A) with one more robot's (A,) row after the others."""
        return JointStepStatistics(
            **{
                f.name: torch.cat((getattr(self, f.name), getattr(row, f.name).unsqueeze(0)))
                for f in fields(self)
            }
        )

    def over_time(self) -> JointStepStatistics:
        """Per-frame statistics (B, A) broadcast over an action chunk's time axis (B, 1, A)."""
        return JointStepStatistics(**{f.name: getattr(self, f.name).unsqueeze(-2) for f in fields(self)})

    @property
    def knows_joint_limits(self) -> bool:
        """Whether any joint has a finite limit."""
        return bool(torch.isfinite(self.joint_lower).any() or torch.isfinite(self.joint_upper).any())


class JointStepNormaliser:
    """Maps joint positions, velocities and steps to the policy's normalised units and back."""

    def __init__(self, statistics: JointStepStatistics) -> None:
        self.statistics = statistics

    def position(self, q: Tensor) -> Tensor:
        """q in [-1, 1] over the state range and its margin."""
        s = self.statistics
        return 2 * (q - s.state_low) / (s.state_high - s.state_low) - 1

    def scaled_position(self, q: Tensor) -> Tensor:
        """q about the centre of the state range in velocity units: two frames' difference is their
        normalised velocity."""
        s = self.statistics
        return (q - (s.state_low + s.state_high) / 2) / s.velocity_scale

    def velocity(self, q: Tensor, q_previous: Tensor) -> Tensor:
        """(q_t - q_(t-1)) over the velocity scale."""
        return (q - q_previous) / self.statistics.velocity_scale

    def state(self, q: Tensor, q_previous: Tensor) -> Tensor:
        """The policy's input s = (normalised q_t, normalised q_t - q_(t-1)), (..., 2A)."""
        return torch.cat((self.position(q), self.velocity(q, q_previous)), dim=-1)

    def step(self, step: Tensor) -> Tensor:
        """A joint step a_t = q_(t+1) - q_t in [-1, 1] over the step bounds."""
        s = self.statistics
        return 2 * (step - s.step_low) / (s.step_high - s.step_low) - 1

    def unstep(self, step_n: Tensor) -> Tensor:
        """The joint step (dataset units) of a normalised one."""
        s = self.statistics
        return s.step_low + (step_n + 1) * (s.step_high - s.step_low) / 2

    def mean_step(self) -> Tensor:
        """The mean demonstrated step, normalised (Algorithm 2's first candidate)."""
        return self.step(self.statistics.step_mean)

    def clip_step(self, step: Tensor) -> Tensor:
        """Joint steps (dataset units) clipped to one frame's travel at the speed limits."""
        limit = self.statistics.step_limit
        return torch.maximum(torch.minimum(step, limit), -limit)

    def clip(self, target: Tensor) -> Tensor:
        """Absolute joint targets clipped to the joint limits."""
        s = self.statistics
        return torch.maximum(torch.minimum(target, s.joint_upper), s.joint_lower)


def units_of(info: DatasetInfo) -> DatasetUnits:
    """The units of a dataset's ``observation.state`` / ``action``, from its ``meta/xekbc.json``
    (a dataset without one is taken to hold joint angles in rad). A cross-embodiment dataset's
    shared vector is in rad with no limits of its own (each robot's are in ``observation.embodiment``)."""
    return dataset_units(info.provenance, info.joint_names, str(info.root / PROVENANCE_FILE))


def state_noise(state_noise_std: float, info: DatasetInfo | None, dof: int) -> np.ndarray:
    """(dof,) the training state noise std in the dataset's units: ``state_noise_std`` (rad) times
    each entry's units per radian (a gripper entry: that share of its closed..open range)."""
    units = units_of(info) if info is not None else None
    if units is None or units.size != dof:
        return np.full(dof, float(state_noise_std))
    return float(state_noise_std) * units.per_radian()


def _vector(stats: dict[str, Any], key: str, name: str) -> np.ndarray:
    value = stats.get(key, {}).get(name)
    if value is None:
        raise StatisticsError(f"the dataset statistics have no '{key}' '{name}'")
    return np.asarray(value.cpu() if isinstance(value, Tensor) else value, dtype=np.float32).reshape(-1)


def _frame_ranges(info: DatasetInfo) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step low, high, mean and the largest velocity magnitude from every frame of a local dataset."""
    frames = read_frames(info, (STATE, ACTION))
    return _ranges_of(frames[STATE], frames[ACTION], frames["episode_index"])


def _ranges_of(
    state: np.ndarray, action: np.ndarray, episode: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step low, high, mean and the largest velocity magnitude within episodes, of frames in order."""
    step = action - state
    velocity = (state[1:] - state[:-1])[episode[1:] == episode[:-1]]
    scale = np.abs(velocity).max(axis=0) if len(velocity) else np.abs(step).max(axis=0)
    return step.min(axis=0), step.max(axis=0), step.mean(axis=0), scale


def _has_local_frames(info: DatasetInfo | None) -> bool:
    return info is not None and (info.root / "data").is_dir()


def _step_ranges(
    stats: dict[str, Any], info: DatasetInfo | None, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step low, high, mean and velocity scale from the first source that has them."""
    if STEP_STATS in stats and VELOCITY_STATS in stats:
        velocity = np.maximum(
            np.abs(_vector(stats, VELOCITY_STATS, "min")), np.abs(_vector(stats, VELOCITY_STATS, "max"))
        )
        return (
            _vector(stats, STEP_STATS, "min"),
            _vector(stats, STEP_STATS, "max"),
            _vector(stats, STEP_STATS, "mean"),
            velocity,
        )
    if _has_local_frames(info):
        return _frame_ranges(info)
    estimate = np.float32(ESTIMATED_STEP_SHARE) * (high - low)
    speed = units_of(info).speed_limits() if info is not None else np.full(len(low), np.nan)
    if len(speed) == len(low) and np.isfinite(speed).any():
        known = np.isfinite(speed)
        reach = np.where(known, speed.astype(np.float32) / np.float32(info.fps), estimate).astype(np.float32)
        logger.warning("xekbc_ibc: no joint-step statistics; step bounds from the joint speed limits")
    else:
        reach = estimate
        logger.warning("xekbc_ibc: no joint-step statistics; step bounds estimated from the state range")
    mean = _vector(stats, ACTION, "mean") - _vector(stats, STATE, "mean") if ACTION in stats else 0 * reach
    return -reach, reach, mean.astype(np.float32), reach


def fit_statistics(
    stats: dict[str, Any],
    dof: int,
    state_noise_std: float,
    bound_margin: float,
    info: DatasetInfo | None = None,
) -> JointStepStatistics:
    """The policy's statistics from LeRobot's dataset statistics (and, through ``info``, the dataset's
    units and joint limits, and its frames when the statistics lack the joint steps), all in the
    dataset's units; ``state_noise_std`` is in rad (converted by ``state_noise``). A cross-embodiment
    dataset gets a row per robot (``fit_per_robot``)."""
    if info is not None and info.cross_embodiment:
        return fit_per_robot(info, dof, state_noise_std, bound_margin)
    low, high = _vector(stats, STATE, "min"), _vector(stats, STATE, "max")
    if len(low) != dof:
        raise StatisticsError(f"'{STATE}' statistics have {len(low)} entries, the policy {dof} joints")
    lower, upper, step_limit = np.full(dof, -np.inf), np.full(dof, np.inf), np.full(dof, np.inf)
    units = units_of(info) if info is not None else None
    if units is not None and units.size == dof:
        lower, upper = units.limits()
        step_limit = units.speed_limits() / float(info.fps)
    ranges = _step_ranges(stats, info, low, high)
    noise = state_noise(state_noise_std, info, dof)
    return _fitted(low, high, *ranges, noise, bound_margin, lower, upper, step_limit)


def fit_per_robot(
    info: DatasetInfo, dof: int, state_noise_std: float, bound_margin: float
) -> JointStepStatistics:
    """(K, A) statistics of a cross-embodiment dataset, a row per robot in ``xekbc.robot_id`` order:
    each robot's state, step and velocity ranges from its own frames, and its joint limits, at its
    entries of the shared vector; an entry it has no joint for holds 0, and is clipped to 0."""
    placed = (info.provenance or {}).get(PLACED_KEY)
    if placed:
        raise StatisticsError(
            f"{info.root}: robot '{placed.get('robot')}' placed in the layout of {placed.get('policy')} "
            "(xekbc place-robot), to fine-tune that policy: lerobot-train --policy.path=OUT/policy"
        )
    robots = sorted(merged_robots(info).values(), key=lambda robot: robot.index)
    if [robot.index for robot in robots] != list(range(len(robots))):
        raise StatisticsError(
            f"{info.root / PROVENANCE_FILE}: the robots' indices are not 0..{len(robots) - 1}"
        )
    if not _has_local_frames(info):
        raise StatisticsError(
            f"{info.root}: a cross-embodiment dataset's per-robot statistics need its frames"
        )
    frames = read_frames(info, (STATE, ACTION, ROBOT_ID))
    if frames[STATE].shape[1] != dof:
        raise StatisticsError(f"'{STATE}' has {frames[STATE].shape[1]} entries, the policy {dof} joints")
    rows = []
    for robot in robots:
        own = frames[ROBOT_ID][:, 0].astype(int) == robot.index
        if not own.any():
            raise StatisticsError(f"{info.root}: robot '{robot.name}' has no frames")
        limits = robot.joint_limits
        lower, upper = (robot.shared(np.asarray(limits[k], dtype=np.float64)) for k in ("lower", "upper"))
        speed = limits.get("velocity") or [None] * len(robot.indices)
        step_limit = robot.shared(np.array([np.inf if v is None else v for v in speed]) / float(info.fps))
        state, action, episode = frames[STATE][own], frames[ACTION][own], frames["episode_index"][own]
        rows.append(
            _robot_row(state, action, episode, lower, upper, step_limit, state_noise_std, bound_margin)
        )
    return stack_rows(rows)


def fit_placed_robot(
    info: DatasetInfo, robot: PlacedRobot, state_noise_std: float, bound_margin: float
) -> JointStepStatistics:
    """(A,) statistics of a robot outside a cross-embodiment policy's set (``datasets.placement``),
    from its own dataset's frames put into the shared vector: its normalisation, not training."""
    units = units_of(info)
    frames = read_frames(info, (STATE, ACTION))
    state, action = (robot.shared(units.to_chain(frames[key])) for key in (STATE, ACTION))
    low, high = units.limits()
    limits = [robot.shared(units.to_chain(np.asarray(v, dtype=np.float64))) for v in (low, high)]
    step_limit = robot.shared(np.asarray(units.velocity, dtype=np.float64) / float(info.fps))
    return _robot_row(
        state, action, frames["episode_index"], *limits, step_limit, state_noise_std, bound_margin
    )


def stack_rows(rows: list[JointStepStatistics]) -> JointStepStatistics:
    """(K, A) statistics of K robots' (A,) rows."""
    return JointStepStatistics(
        **{f.name: torch.stack([getattr(r, f.name) for r in rows]) for f in fields(rows[0])}
    )


def _robot_row(
    state: np.ndarray,
    action: np.ndarray,
    episode: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    step_limit: np.ndarray,
    state_noise_std: float,
    bound_margin: float,
) -> JointStepStatistics:
    """One robot's statistics (A,) from its frames in the shared vector (0 where it has no joint)."""
    sigma = np.full(state.shape[1], float(state_noise_std))  # the noise step perturbs every entry
    ranges = _ranges_of(state, action, episode)
    low, high = state.min(axis=0), state.max(axis=0)
    return _fitted(low, high, *ranges, sigma, bound_margin, lower, upper, step_limit)


def _fitted(
    low: np.ndarray,
    high: np.ndarray,
    step_low: np.ndarray,
    step_high: np.ndarray,
    step_mean: np.ndarray,
    velocity_scale: np.ndarray,
    sigma64: np.ndarray,
    margin: float,
    lower: np.ndarray,
    upper: np.ndarray,
    step_limit: np.ndarray,
) -> JointStepStatistics:
    """The normalisation ranges of observed state and step ranges widened for the training noise
    ``sigma64`` (per entry, float64) and ``margin``; the limits as given (an unknown speed: NaN or
    infinite, no step limit)."""
    # Perturbed states and the steps back from them lie up to NOISE_BOUND_SIGMAS x state_noise_std
    # further out; a joint the data never moves still gets that much room (and a velocity scale of
    # one standard deviation), so that the noise does not blow up its normalised value.
    # The per-entry noise is computed in float64 and rounded once, so that a dataset in radians
    # gets bit for bit the statistics of a scalar noise.
    low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
    step_low, step_high = np.asarray(step_low, np.float32), np.asarray(step_high, np.float32)
    sigma = np.maximum(sigma64, 1e-6).astype(np.float32)
    reach = (NOISE_BOUND_SIGMAS * sigma64).astype(np.float32)
    span = np.maximum(high - low, np.maximum(2 * (NOISE_BOUND_SIGMAS * sigma64), 1e-6).astype(np.float32))
    step_span = np.maximum(step_high - step_low, 1e-6)
    middle = (high + low) / 2

    def tensor(value: np.ndarray) -> Tensor:
        return torch.as_tensor(np.asarray(value, dtype=np.float32), dtype=torch.float32)

    return JointStepStatistics(
        state_low=tensor(middle - (0.5 + margin) * span),
        state_high=tensor(middle + (0.5 + margin) * span),
        velocity_scale=tensor(np.maximum(np.asarray(velocity_scale, np.float32), sigma)),
        step_low=tensor(step_low - margin * step_span - reach),
        step_high=tensor(step_high + margin * step_span + reach),
        step_mean=tensor(step_mean),
        joint_lower=tensor(lower),
        joint_upper=tensor(upper),
        step_limit=tensor(np.where(np.isnan(step_limit), np.inf, step_limit)),
    )


def dataset_info(meta: Any) -> DatasetInfo | None:
    """Our view of LeRobot's dataset metadata (its root, and our provenance file there), or None."""
    root = getattr(meta, "root", None)
    if meta is None or root is None:
        return None
    from pathlib import Path

    root = Path(root)
    return DatasetInfo(root=root, repo_id=str(meta.repo_id), meta=meta, provenance=read_provenance(root))
