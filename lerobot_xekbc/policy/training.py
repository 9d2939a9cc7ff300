"""Training an ``xekbc_ibc`` policy in this process as ``lerobot-train`` would, for tests and benchmarks.

Batches are drawn in the order LeRobot's loader draws them, each frame gets LeRobot's two-frame
window, and the gradients are clipped as the trainer clips them, so results match the trainer's
without writing a checkpoint.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch
from lerobot.utils.constants import OBS_STATE

from lerobot_xekbc.datasets import ACTION, STATE, TIMESTAMP, DatasetInfo, read_frames
from lerobot_xekbc.ebm.denormals import flush_denormals


def dataset_tensors(info: DatasetInfo) -> tuple[torch.Tensor, torch.Tensor]:
    """(T, A) ``observation.state`` and ``action`` of every frame of a dataset, as float32 tensors."""
    frames = read_frames(info, (STATE, ACTION))
    return torch.as_tensor(frames[STATE]).float(), torch.as_tensor(frames[ACTION]).float()


def frame_timestamps(info: DatasetInfo) -> torch.Tensor:
    """(T,) ``timestamp`` of every frame of a dataset (its time since its episode's start, s)."""
    return torch.as_tensor(read_frames(info, (TIMESTAMP,))[TIMESTAMP]).float().reshape(-1)


def epoch_batches(frames: int, batch_size: int, seed: int) -> Iterator[torch.Tensor]:
    """Frame indices batch by batch, as ``lerobot-train``'s loader draws them: LeRobot's own
    ``EpisodeAwareSampler`` (every epoch a new shuffle of all frames, a function of ``seed`` and the
    epoch), cut into batches of ``batch_size`` and a last, smaller one (no drop_last)."""
    from lerobot.datasets import EpisodeAwareSampler

    sampler = EpisodeAwareSampler([0], [frames], shuffle=True, seed=seed)
    while True:
        yield from torch.tensor(list(sampler)).split(batch_size)


def train_in_process(
    policy,
    states: torch.Tensor,
    actions: torch.Tensor,
    steps: int,
    batch_size: int,
    seed: int,
    previous: torch.Tensor | None = None,
    use_amp: bool = False,
    timestamps: torch.Tensor | None = None,
) -> None:  # noqa: ANN001
    """``steps`` updates of ``policy`` by its optimiser preset (Adam, the gradients' norm clipped at
    the preset's ``grad_clip_norm``) with LeRobot's two-frame window and its loader's batches
    (``epoch_batches``), as ``lerobot-train`` feeds them; a quick path for benchmarks and tests.
    ``previous`` (T, A) is every frame's q_(t-k), k the policy's ``velocity_frames`` (the dataset's
    previous-state column, which keeps episodes apart); without it the frames are one episode (its
    first frame standing in before it). ``use_amp``
    runs the loss under bfloat16 autocast, as ``lerobot-train --policy.use_amp=true`` does on a CPU.
    ``timestamps`` (T,) is every frame's time since its episode's start (LeRobot's ``timestamp``),
    which a policy with ``clock_input`` takes; without it, frame t of the one episode is at t / fps."""
    optimiser_preset = policy.config.get_optimizer_preset()
    optimiser = optimiser_preset.build(policy.parameters())
    preset = policy.config.get_scheduler_preset()
    scheduler = preset.build(optimiser, steps) if preset is not None else None
    lag = policy.config.velocity_span
    batches = epoch_batches(len(states), batch_size, seed)
    if timestamps is None and policy.config.clock_input:
        if previous is not None:
            raise ValueError("a policy with clock_input needs the frames' timestamps beside `previous`")
        timestamps = policy.config.frame_seconds(torch.arange(len(states)))
    with flush_denormals():
        policy.train()
        for _ in range(steps):
            index = next(batches)
            before = states[(index - lag).clamp_min(0)] if previous is None else previous[index]
            batch = {OBS_STATE: torch.stack((before, states[index]), 1), "action": actions[index]}
            if timestamps is not None:
                batch[TIMESTAMP] = timestamps[index]
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=use_amp):
                loss, _ = policy.forward(batch)
            optimiser.zero_grad()
            loss.backward()
            if optimiser_preset.grad_clip_norm > 0:  # as lerobot-train clips them
                torch.nn.utils.clip_grad_norm_(policy.parameters(), optimiser_preset.grad_clip_norm)
            optimiser.step()
            if scheduler is not None:  # stepped every update, as lerobot-train steps it
                scheduler.step()
            policy.update()  # lerobot-train's hook after each optimiser step (the weight average)
    policy.eval()
