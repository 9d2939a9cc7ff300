"""The ``counter_examples`` choice of the ``xekbc_ibc`` configuration: which proposal draws InfoNCE's
counter-examples (``--policy.counter_examples.type=model --policy.counter_examples.fraction=0.5``)."""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass

import draccus
import torch

from lerobot_xekbc.ebm.proposals import (
    AroundCentresProposal,
    AroundSourcesProposal,
    Proposal,
    UniformProposal,
    kernel_count,
)
from lerobot_xekbc.errors import ParameterError


@dataclass
class CounterExampleConfig(draccus.ChoiceRegistry, abc.ABC):
    """A counter-example proposal: uniform in the normalised action box, or mixed with a kernel."""

    @property
    def type(self) -> str:
        """The registered name of the choice."""
        return self.get_choice_name(self.__class__)

    @abc.abstractmethod
    def proposal(
        self,
        negatives: int,
        positive: torch.Tensor,
        low: torch.Tensor,
        high: torch.Tensor,
        minimum: Callable[[], torch.Tensor],
    ) -> Proposal:
        """The proposal of ``negatives`` counter-examples for one batch: ``positive`` (B, A) are its
        demonstrated steps and ``minimum()`` where the energy is lowest now for each of its states
        (both normalised)."""


@dataclass
class _KernelMixture(CounterExampleConfig):
    """Checks shared by the proposals that mix a kernel into the uniform counter-examples."""

    fraction: float = 0.5
    std: float = 0.1

    def __post_init__(self) -> None:
        name = f"counter_examples ({self.type})"
        if not 0.0 < self.fraction <= 1.0:
            raise ParameterError(
                f"{name}: fraction must be in (0, 1], got {self.fraction}", "fraction", "in (0, 1]"
            )
        if not self.std > 0.0:
            raise ParameterError(f"{name}: std must be positive, got {self.std}", "std", "positive")

    def count(self, negatives: int) -> int:
        """How many of ``negatives`` counter-examples the kernel draws."""
        return kernel_count(self.fraction, negatives)


@CounterExampleConfig.register_subclass("uniform")
@dataclass
class UniformCounterExamples(CounterExampleConfig):
    """IBC's: every counter-example uniform in the normalised action box (a constant density, so no
    correction is needed). No options."""

    def proposal(self, negatives, positive, low, high, minimum) -> Proposal:  # noqa: ANN001
        return UniformProposal(low, high)


@CounterExampleConfig.register_subclass("local")
@dataclass
class LocalCounterExamples(_KernelMixture):
    """``fraction`` of the counter-examples drawn around the demonstrated step itself, N(0, ``std``²)
    in the normalised box, to sharpen the energy near it. Their proposal depends on the positive, so
    no sampled-softmax correction applies: the energy then models p(a|s) / q(a).

    Args:
        fraction: Share of the counter-examples drawn around the demonstrated step, in (0, 1].
        std: Standard deviation of their offset from it (normalised action units).
    """

    fraction: float = 0.5
    std: float = 0.1

    def proposal(self, negatives, positive, low, high, minimum) -> Proposal:  # noqa: ANN001
        count = self.count(negatives)
        return AroundCentresProposal(low, high, count, corrected=False, centres=positive, std=self.std)


@CounterExampleConfig.register_subclass("batch")
@dataclass
class BatchCounterExamples(_KernelMixture):
    """``fraction`` of the counter-examples are the demonstrated steps of other frames of the batch,
    each moved by N(0, ``std``²) (normalised), so that telling a state's step from the others' takes
    the state; corrected by their log-density, so the energy still models p(a|s).

    Args:
        fraction: Share of the counter-examples taken from the batch's demonstrated steps, in (0, 1].
        std: Standard deviation of the offset added to each (normalised action units).
    """

    fraction: float = 0.5
    std: float = 0.05

    def proposal(self, negatives, positive, low, high, minimum) -> Proposal:  # noqa: ANN001
        return AroundSourcesProposal(low, high, self.count(negatives), sources=positive, std=self.std)


@CounterExampleConfig.register_subclass("model")
@dataclass
class ModelCounterExamples(_KernelMixture):
    """``fraction`` of the counter-examples drawn around the energy's current minimum for the state,
    N(0, ``std``²) (normalised): where the model puts its mass, so InfoNCE keeps a gradient once the
    uniform ones all score far above the demonstrated step. Corrected by their log-density.

    Args:
        fraction: Share of the counter-examples drawn around the energy's minimum, in (0, 1].
        std: Standard deviation of their offset from it (normalised action units).
    """

    fraction: float = 0.5
    std: float = 0.15

    def proposal(self, negatives, positive, low, high, minimum) -> Proposal:  # noqa: ANN001
        return AroundCentresProposal(low, high, self.count(negatives), centres=minimum, std=self.std)
