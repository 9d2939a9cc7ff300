"""How a joint-space policy does on its demonstration without a simulator.

A policy fed its own actions (start from an episode's first state, take each action as the next
state), compared by joint RMSE with holding the first pose still (below 0.5 means the rollout
follows the motion); its teacher-forced step error; and how much of an offset it corrects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from lerobot.utils.constants import OBS_STATE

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


@torch.no_grad()
def teacher_forced_error(policy, states: torch.Tensor, actions: torch.Tensor) -> float:  # noqa: ANN001
    """Mean norm of (predicted - demonstrated) joint step over the mean demonstrated step norm, with
    the policy given each demonstrated window (frame t-1, t) for t >= 1: how well it fits its data."""
    policy.eval()
    policy.reset()
    predicted = policy.select_action({OBS_STATE: torch.stack((states[:-1], states[1:]), 1)}) - states[1:]
    demonstrated = actions[1:] - states[1:]
    return float((predicted - demonstrated).norm(dim=1).mean() / demonstrated.norm(dim=1).mean())


@torch.no_grad()
def correction_gain(policy, states: torch.Tensor, offset: float = 0.03) -> float:  # noqa: ANN001
    """How much of an offset from the demonstration the policy's next step undoes: each demonstrated
    window (frame t-1, t) is shifted by +-``offset`` (the dataset's units: rad for URDF angles)
    along the unit vector from the episode's mean state to q_t, and the gain is the difference of
    the predicted steps' components along it over 2 x offset. 1 undoes the offset in one step (what
    the state-noise training asks for), 0 ignores it."""
    policy.eval()
    centre = states.mean(dim=0)
    q, q_previous = states[1:], states[:-1]
    outward = (q - centre) / (q - centre).norm(dim=1, keepdim=True).clamp_min(1e-9)
    along = []
    for sign in (1.0, -1.0):
        shift = sign * offset * outward
        policy.reset()
        step = policy.select_action({OBS_STATE: torch.stack((q_previous + shift, q + shift), 1)}) - (
            q + shift
        )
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
