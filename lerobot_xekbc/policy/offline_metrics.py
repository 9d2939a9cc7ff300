"""How a joint-space policy does on its demonstration without a simulator.

A policy fed its own actions (start from an episode's first state, take each action as the next
state), compared by joint RMSE with holding the first pose still (below 0.5 means the rollout
follows the motion); its teacher-forced step error, and that error split along and across the
demonstrated step; and how much of an offset it corrects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_xekbc.datasets import TIMESTAMP
from lerobot_xekbc.retarget.metrics import path_rmse


@dataclass(frozen=True)
class RolloutComparison:
    """Joint RMSE (the dataset's units, over the joints' Euclidean norm) of the rollout and of holding
    the first pose."""

    rollout_rmse: float
    hold_rmse: float

    @property
    def ratio(self) -> float:
        return self.rollout_rmse / self.hold_rmse if self.hold_rmse > 0 else float("inf")


@torch.no_grad()
def own_action_rollout(policy, states: torch.Tensor) -> torch.Tensor:  # noqa: ANN001
    """(T, A) joint positions: the episode's first state, then each ``select_action`` of the last."""
    policy.eval()
    policy.reset()
    q, path = states[:1], [states[:1]]
    for _ in range(len(states) - 1):
        q = policy.select_action({OBS_STATE: q})
        path.append(q)
    return torch.cat(path)


def _windows(policy, previous: torch.Tensor, states: torch.Tensor, seconds: torch.Tensor | None) -> dict:  # noqa: ANN001
    """A batch of demonstrated windows (q_(t-k), q_t), with each row's ``timestamp`` for a policy
    that takes the clock (``seconds``, or frame t of one episode at t / its ``clock_fps``)."""
    batch = {OBS_STATE: torch.stack((previous, states), 1)}
    config = getattr(policy, "config", None)
    if getattr(config, "clock_input", False):
        if seconds is None:
            lag = _velocity_frames(policy)
            seconds = config.frame_seconds(torch.arange(lag, lag + len(states)))
        batch[TIMESTAMP] = seconds
    return batch


def _velocity_frames(policy) -> int:  # noqa: ANN001
    """Frames the policy's velocity spans (1 for a stand-in without an xekbc_ibc configuration)."""
    return int(getattr(getattr(policy, "config", None), "velocity_span", 1))


@torch.no_grad()
def teacher_forced_error(policy, states: torch.Tensor, actions: torch.Tensor) -> float:  # noqa: ANN001
    """Mean norm of (predicted - demonstrated) joint step over the mean demonstrated step norm, with
    the policy given each demonstrated window (frame t-k, t) for t >= k, k its ``velocity_frames``:
    how well it fits its data."""
    lag = _velocity_frames(policy)
    policy.eval()
    policy.reset()
    predicted = policy.select_action(_windows(policy, states[:-lag], states[lag:], None)) - states[lag:]
    demonstrated = actions[lag:] - states[lag:]
    return float((predicted - demonstrated).norm(dim=1).mean() / demonstrated.norm(dim=1).mean())


@dataclass(frozen=True)
class StepShares:
    """Each teacher-forced pick against its frame's demonstrated step d: ``along`` = <pick, d> / |d|²
    (1 is the demonstrated length, below 1 a short step) and ``across`` = the pick's distance from
    d's line over |d| (0 is the demonstrated direction)."""

    along: np.ndarray
    across: np.ndarray

    @property
    def median_along(self) -> float:
        return float(np.median(self.along))

    @property
    def median_across(self) -> float:
        return float(np.median(self.across))


@torch.no_grad()
def step_shares(
    policy,  # noqa: ANN001
    states: torch.Tensor,
    actions: torch.Tensor,
    previous: torch.Tensor | None = None,
    rest: float = 0.1,
    timestamps: torch.Tensor | None = None,
) -> StepShares:
    """The policy's step from each demonstrated window against the demonstrated step, frame by frame
    (``StepShares``): a pick of the right direction but short says the rollout will lag, one off the
    line that it will cut the path. ``previous`` (T, A) is every frame's q_(t-k) (the dataset's
    column, which keeps episodes apart); without it the windows are frames (t-k, t) of one episode,
    k the policy's ``velocity_frames``; ``timestamps`` (T,) every frame's time since its episode's
    start, for a policy that takes the clock (without it, frame t of the one episode at t / fps).
    Frames whose step is under ``rest`` of the median step (the arm at rest) are left out."""
    lag = _velocity_frames(policy)
    if previous is None:
        states, previous, actions = states[lag:], states[:-lag], actions[lag:]
    policy.eval()
    policy.reset()
    picked = policy.select_action(_windows(policy, previous, states, timestamps)) - states
    demonstrated = actions - states
    length = demonstrated.norm(dim=1)
    moving = length > rest * length.median()
    picked, demonstrated, length = picked[moving], demonstrated[moving], length[moving]
    along = (picked * demonstrated).sum(dim=1) / length**2
    across = (picked - along[:, None] * demonstrated).norm(dim=1) / length
    return StepShares(along.numpy(), across.numpy())


@torch.no_grad()
def correction_gain(policy, states: torch.Tensor, offset: float = 0.03) -> float:  # noqa: ANN001
    """How much of an offset from the demonstration the policy's next step undoes: each demonstrated
    window (frame t-k, t; k the policy's ``velocity_frames``) is shifted by +-``offset`` (the dataset's units: rad for URDF angles)
    along the unit vector from the episode's mean state to q_t, and the gain is the difference of
    the predicted steps' components along it over 2 x offset. 1 undoes the offset in one step (what
    the state-noise training asks for), 0 ignores it."""
    policy.eval()
    centre = states.mean(dim=0)
    lag = _velocity_frames(policy)
    q, q_previous = states[lag:], states[:-lag]
    outward = (q - centre) / (q - centre).norm(dim=1, keepdim=True).clamp_min(1e-9)
    along = []
    for sign in (1.0, -1.0):
        shift = sign * offset * outward
        policy.reset()
        step = policy.select_action(_windows(policy, q_previous + shift, q + shift, None)) - (q + shift)
        along.append((step * outward).sum(dim=1).mean())
    return float((along[1] - along[0]) / (2 * offset))


def compare_with_hold(rollout: np.ndarray, reference: np.ndarray) -> RolloutComparison:
    """RMSE of ``rollout`` and of the constant first pose against ``reference`` (both (T, A))."""
    rollout, reference = np.asarray(rollout, float), np.asarray(reference, float)
    if rollout.shape != reference.shape:
        raise ValueError(f"rollout {rollout.shape} and reference {reference.shape} must have the same shape")
    return RolloutComparison(
        path_rmse(rollout, reference), path_rmse(np.broadcast_to(reference[0], reference.shape), reference)
    )
