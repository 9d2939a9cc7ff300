"""Counter-example proposals: each draws InfoNCE's counter-examples and states their log-density.

InfoNCE with counter-examples from a proposal q learns log p(a|s) - log q(a); subtracting log q from
every candidate's logit (the sampled-softmax correction) restores p(a|s). A proposal object owns both
its sampler and its density, so the correction is always that of the sampler that drew the batch.
All of them mix uniform counter-examples in the action box with a kernel part: ``kernel_count`` of
the ``count`` drawn come from the kernel, so the mixture weight is ``kernel_count / count``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

from lerobot_xekbc.ebm.loss import (
    batch_counter_examples,
    centred_counter_examples,
    centred_proposal_log_density,
    proposal_log_density,
    uniform_counter_examples,
)


@dataclass
class Proposal(ABC):
    """Counter-examples inside the box [low, high]: ``count - kernel_count`` uniform ones, then
    ``kernel_count`` from the proposal's kernel."""

    low: torch.Tensor
    high: torch.Tensor
    kernel_count: int = 0
    # Whether InfoNCE subtracts log q from the logits (False: the energy learns p(a|s) / q(a)).
    corrected: bool = True

    def sample(self, batch: int, count: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """(batch, count, A) counter-examples: the uniform ones first, then the kernel's."""
        if not 0 <= self.kernel_count <= count:
            raise ValueError(f"kernel_count must be in [0, {count}], got {self.kernel_count}")
        uniform = uniform_counter_examples(batch, count - self.kernel_count, self.low, self.high, generator)
        if self.kernel_count == 0:
            return uniform
        return torch.cat((uniform, self._kernel_sample(batch, generator)), dim=1)

    def log_density(self, candidates: torch.Tensor, count: int) -> torch.Tensor:
        """log q (B, N) of candidates (B, N, A) under the mixture that ``sample(batch, count)`` draws."""
        return self._mixture_log_density(candidates, self.kernel_count / count)

    @abstractmethod
    def _kernel_sample(self, batch: int, generator: torch.Generator | None) -> torch.Tensor:
        """(batch, kernel_count, A) counter-examples from the kernel."""

    @abstractmethod
    def _mixture_log_density(self, candidates: torch.Tensor, share: float) -> torch.Tensor:
        """log((1 - share) U + share K) at the candidates."""


@dataclass
class UniformProposal(Proposal):
    """Uniform counter-examples in the box (IBC's): a constant density, so no correction is needed."""

    corrected: bool = False

    def _kernel_sample(self, batch: int, generator: torch.Generator | None) -> torch.Tensor:
        return uniform_counter_examples(batch, self.kernel_count, self.low, self.high, generator)

    def _mixture_log_density(self, candidates: torch.Tensor, share: float) -> torch.Tensor:
        return (-torch.log(self.high - self.low).sum()).expand(candidates.shape[:-1])


@dataclass
class AroundCentresProposal(Proposal):
    """The kernel part moves each state's centre (B, A) by N(0, std^2), clipped into the box.

    ``centres`` may be a function, called once at the first draw: the energy's current minimum is
    found only when the batch needs it, after the uniform counter-examples are drawn.
    """

    centres: torch.Tensor | Callable[[], torch.Tensor] | None = None
    std: float = 0.1
    _resolved: torch.Tensor | None = field(default=None, init=False, repr=False)

    def centre(self) -> torch.Tensor:
        """The kernel's centres (B, A)."""
        if self._resolved is None:
            self._resolved = self.centres() if callable(self.centres) else self.centres
        return self._resolved

    def _kernel_sample(self, batch: int, generator: torch.Generator | None) -> torch.Tensor:
        return centred_counter_examples(
            self.centre(), self.kernel_count, self.std, self.low, self.high, generator
        )

    def _mixture_log_density(self, candidates: torch.Tensor, share: float) -> torch.Tensor:
        return centred_proposal_log_density(candidates, self.centre(), share, self.std, self.low, self.high)


@dataclass
class AroundSourcesProposal(Proposal):
    """The kernel part picks one of ``sources`` (M, A) uniformly and moves it by N(0, std^2)."""

    sources: torch.Tensor | None = None
    std: float = 0.05

    def _kernel_sample(self, batch: int, generator: torch.Generator | None) -> torch.Tensor:
        return batch_counter_examples(
            self.sources, batch, self.kernel_count, self.std, self.low, self.high, generator
        )

    def _mixture_log_density(self, candidates: torch.Tensor, share: float) -> torch.Tensor:
        with torch.no_grad():
            return proposal_log_density(candidates, self.sources, share, self.std, self.low, self.high)


def kernel_count(fraction: float, count: int) -> int:
    """How many of ``count`` counter-examples a kernel holding ``fraction`` of them draws."""
    return int(round(fraction * count))
