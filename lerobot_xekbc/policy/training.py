"""Training an ``xekbc_ibc`` policy in this process as ``lerobot-train`` would, for tests and benchmarks.

Batches are drawn as LeRobot's loader draws them and each frame gets LeRobot's two-frame window, so
results match the trainer's without writing a checkpoint.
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


def epoch_batches(frames: int, batch_size: int, generator: torch.Generator) -> Iterator[torch.Tensor]:
    """Frame indices batch by batch, as ``lerobot-train``'s loader draws them: every epoch a new
    shuffle of all frames, cut into batches of ``batch_size`` and a last, smaller one (no drop_last)."""
    while True:
        yield from torch.randperm(frames, generator=generator).split(batch_size)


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
    """``steps`` Adam updates of ``policy`` with LeRobot's two-frame window and its loader's batches
    (``epoch_batches``), as ``lerobot-train`` feeds them; a quick path for benchmarks and tests.
    ``previous`` (T, A) is every frame's q_(t-k), k the policy's ``velocity_frames`` (the dataset's
    previous-state column, which keeps episodes apart); without it the frames are one episode (its
    first frame standing in before it). ``use_amp``
    runs the loss under bfloat16 autocast, as ``lerobot-train --policy.use_amp=true`` does on a CPU.
    ``timestamps`` (T,) is every frame's time since its episode's start (LeRobot's ``timestamp``),
    which a policy with ``clock_input`` takes; without it, frame t of the one episode is at t / fps."""
    optimiser = torch.optim.Adam(policy.parameters(), lr=policy.config.optimizer_lr)
    preset = policy.config.get_scheduler_preset()
    scheduler = preset.build(optimiser, steps) if preset is not None else None
    generator = torch.Generator().manual_seed(seed)
    lag = policy.config.velocity_span
    batches = epoch_batches(len(states), batch_size, generator)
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
            optimiser.step()
            if scheduler is not None:  # stepped every update, as lerobot-train steps it
                scheduler.step()
            policy.update()  # lerobot-train's hook after each optimiser step (the weight average)
    policy.eval()
