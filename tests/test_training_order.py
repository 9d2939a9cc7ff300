"""In-process training draws its batches as ``lerobot-train``'s loader does (LeRobot's own sampler),
so in-process figures are samples of the trainer's."""

from __future__ import annotations

from itertools import islice

import torch
from lerobot.datasets import EpisodeAwareSampler

from lerobot_xekbc.policy.training import epoch_batches


def test_batches_follow_lerobots_sampler_epoch_by_epoch() -> None:
    frames, batch = 10, 4
    drawn = list(islice(epoch_batches(frames, batch, seed=3), 6))  # two epochs of 4 + 4 + 2
    assert [len(b) for b in drawn] == [4, 4, 2, 4, 4, 2]  # no drop_last, as lerobot-train loads
    sampler = EpisodeAwareSampler([0], [frames], shuffle=True, seed=3)
    for epoch in (0, 1):
        order = torch.cat(drawn[3 * epoch : 3 * epoch + 3])
        assert sorted(order.tolist()) == list(range(frames))  # every frame once per epoch
        assert order.tolist() == list(sampler)  # in the sampler's order for that epoch
    assert not torch.equal(torch.cat(drawn[:3]), torch.cat(drawn[3:]))  # a new shuffle each epoch
    other = torch.cat(list(islice(epoch_batches(frames, batch, seed=4), 3)))
    assert not torch.equal(other, torch.cat(drawn[:3]))  # and another for another seed
