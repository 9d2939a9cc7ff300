"""An exponential moving average of the energy's weights (Polyak averaging), the network the policy
searches at inference when ``ema_decay`` is set.

The last weights of a run are one draw from where the optimiser wanders at a constant learning rate;
their average over the last hundred-odd steps sits nearer the middle. The average takes in the live
network after every optimiser step, in the policy's ``update``, which ``lerobot-train`` calls after
each step (as it does for TD-MPC's target network), and it is saved and resumed with the model's
weights.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

# The average's warm-up: step n takes the weights with decay min(ema_decay, (1 + n) / (WARM_UP + n)),
# so that a short run is not left near its first weights.
WARM_UP = 10


class WeightAverage(nn.Module):
    """``average``, a copy of a network without gradients, moved toward the network's weights by
    ``update``; ``updates`` counts the calls (a buffer, saved with the checkpoint). The count is read
    from the buffer once after construction or loading and kept on the host from then on, so that a
    training step on a GPU does not wait for the device to read it back."""

    def __init__(self, network: nn.Module, decay: float) -> None:
        super().__init__()
        if not 0.0 < decay < 1.0:
            raise ValueError(f"the weight average's decay must be in (0, 1), got {decay}")
        self.decay = decay
        self.average = copy.deepcopy(network).requires_grad_(False)
        self.register_buffer("updates", torch.zeros((), dtype=torch.long))
        self._count: int | None = None  # the host's copy of ``updates``, None until read

    def _load_from_state_dict(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
        super()._load_from_state_dict(*args, **kwargs)
        self._count = None  # a loaded count replaces the host's copy

    def count(self) -> int:
        """The updates so far (``updates``, read from the device only the first time)."""
        if self._count is None:
            self._count = int(self.updates)
        return self._count

    def current_decay(self) -> float:
        """The decay of the next update, after the warm-up."""
        n = self.count()
        return min(self.decay, (1 + n) / (WARM_UP + n))

    @torch.no_grad()
    def update(self, network: nn.Module) -> None:
        """average <- decay * average + (1 - decay) * network, parameter by parameter."""
        weight = 1.0 - self.current_decay()
        for kept, live in zip(self.average.parameters(), network.parameters(), strict=True):
            kept.lerp_(live.detach(), weight)
        for kept, live in zip(self.average.buffers(), network.buffers(), strict=True):
            kept.copy_(live)
        self.updates += 1
        self._count = self.count() + 1
