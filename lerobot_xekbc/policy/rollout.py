"""A policy fed its own actions (no simulator), and how far that drifts from the demonstration.

The issue's yardstick for a joint-space policy: start from an episode's first state, take each
action as the next state, and compare the joint RMSE to the demonstration with that of holding the
first pose still (below 0.5 means the rollout follows the motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_xekbc.ebm.denormals import flush_denormals
from lerobot_xekbc.retarget.metrics import path_rmse


@dataclass(frozen=True)
class RolloutComparison:
    """Joint RMSE (rad, over the joints' Euclidean norm) of the rollout and of holding the first pose."""

    rollout_rmse: float
    hold_rmse: float

    @property
    def ratio(self) -> float:
        return self.rollout_rmse / self.hold_rmse if self.hold_rmse > 0 else float("inf")


def dataset_frames(repo_id: str, root) -> tuple[torch.Tensor, torch.Tensor]:  # noqa: ANN001
    """(T, A) ``observation.state`` and ``action`` of every frame of a local LeRobotDataset, as float32."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    columns = LeRobotDataset(repo_id, root=root).hf_dataset.with_format("numpy")
    states = torch.as_tensor(np.stack(columns[OBS_STATE])).float()
    return states, torch.as_tensor(np.stack(columns["action"])).float()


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
    window (frame t-1, t) is shifted by +-``offset`` rad along the unit vector from the episode's
    mean state to q_t, and the gain is the difference of the predicted steps' components along it
    over 2 x offset. 1 undoes the offset in one step (what the state-noise training asks for), 0
    ignores it."""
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


def epoch_batches(frames: int, batch_size: int, generator: torch.Generator):  # noqa: ANN201
    """Frame indices batch by batch, as ``lerobot-train``'s loader draws them: every epoch a new
    shuffle of all frames, cut into batches of ``batch_size`` and a last, smaller one (no drop_last)."""
    while True:
        yield from torch.randperm(frames, generator=generator).split(batch_size)


def train_in_process(
    policy, states: torch.Tensor, actions: torch.Tensor, steps: int, batch_size: int, seed: int
) -> None:  # noqa: ANN001
    """``steps`` Adam updates of ``policy`` on one episode's frames with LeRobot's two-frame window
    (frame t-1, t; frame 0 padded with itself) and its loader's batches (``epoch_batches``), as
    ``lerobot-train`` feeds them; a quick path for benchmarks and tests."""
    optimiser = torch.optim.Adam(policy.parameters(), lr=policy.config.optimizer_lr)
    generator = torch.Generator().manual_seed(seed)
    batches = epoch_batches(len(states), batch_size, generator)
    with flush_denormals():
        policy.train()
        for _ in range(steps):
            index = next(batches)
            previous = (index - 1).clamp_min(0)
            batch = {OBS_STATE: torch.stack((states[previous], states[index]), 1), "action": actions[index]}
            loss, _ = policy.forward(batch)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
    policy.eval()
