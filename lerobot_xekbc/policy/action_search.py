"""Where the policy's energy is lowest: the derivative-free searches over the normalised action box
[-1, 1]^A at inference, and the energy's current minimum that model counter-examples centre on."""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext
from dataclasses import replace

import torch
from torch import Tensor, nn

from lerobot_xekbc.ebm import (
    QuadraticEnergy,
    SamplerConfig,
    WellsEnergy,
    importance_sampling,
    softmax_resampling,
)
from lerobot_xekbc.ebm.loss import uniform_counter_examples

SEARCHES = {"importance_sampling": importance_sampling, "softmax_resampling": softmax_resampling}
EXACT_MINIMUM = "minimum"  # the quadratic energy's mu(s) or a wells energy's centre, no search
# Algorithm 2 as it finds the centre of the model counter-examples of an MLP energy during training.
MODEL_SEARCH = SamplerConfig(samples=64, iterations=2)
PRECISIONS = {"float32": None, "bfloat16": torch.bfloat16}
# The energies whose minimum is a network output (``minimum(state, near)``), found without a search.
CLOSED_FORM = (QuadraticEnergy, WellsEnergy)
# How the search's first population is drawn (``first_population``).
STARTS = ("mean_step", "uniform", "previous_step")
# With start "previous_step", the share of the first population drawn around the previous step.
PREVIOUS_STEP_SHARE = 0.5


def _box(mean_step: Tensor) -> Tensor:
    """The upper corner (A,) of the normalised action box, for a mean step of one robot (A,) or of
    each frame's robot (B, A)."""
    return mean_step.new_ones(mean_step.shape[-1])


def evaluation_precision(dtype: str, device: torch.device) -> AbstractContextManager:
    """The context the search evaluates energies in: autocast to ``dtype`` (a key of ``PRECISIONS``)
    on ``device``'s type, or none for float32 (nothing entered on the control loop's path)."""
    if dtype not in PRECISIONS:
        raise ValueError(f"the energy's evaluation dtype must be one of {tuple(PRECISIONS)}, got '{dtype}'")
    cast = PRECISIONS[dtype]
    return nullcontext() if cast is None else torch.autocast(device.type, dtype=cast)


def first_population(
    batch: int,
    count: int,
    mean_step: Tensor,
    generator: torch.Generator | None = None,
    start: str = "mean_step",
    previous_step: Tensor | None = None,
    sigma: float = 0.3,
) -> Tensor:
    """The search's starting candidates (batch, count, A), uniform in the box; with ``start``
    ``"mean_step"`` the first of them is the mean demonstrated step ((A,) or each frame's (B, A));
    with ``"previous_step"`` and the step selected at the previous frame (B, A), that step and a
    ``PREVIOUS_STEP_SHARE`` of them drawn N(previous_step, sigma²) in the box (a warm start: where
    the energy has two minima equally low, the search stays with the one the motion is on)."""
    if start not in STARTS:
        raise ValueError(f"the search's start must be one of {STARTS}, got '{start}'")
    ones = _box(mean_step)
    candidates = uniform_counter_examples(batch, count, -ones, ones, generator)
    if start == "mean_step":
        candidates[:, 0] = mean_step
    elif start == "previous_step" and previous_step is not None:
        near = max(1, int(count * PREVIOUS_STEP_SHARE))
        noise = torch.randn(
            (batch, near, ones.shape[-1]), generator=generator, device=ones.device, dtype=ones.dtype
        )
        centre = previous_step.unsqueeze(1)
        candidates[:, :near] = (centre + sigma * noise).clamp_(-ones, ones)
        candidates[:, 0] = previous_step
    return candidates


@torch.no_grad()
def search(
    method: str,
    energy: nn.Module,
    state: Tensor,
    mean_step: Tensor,
    sampler: SamplerConfig,
    generator: torch.Generator | None = None,
    dtype: str = "float32",
    start: str = "mean_step",
    previous_step: Tensor | None = None,
) -> Tensor:
    """argmin_a E(state, a) (B, A) by ``method`` (a key of ``SEARCHES``), from ``first_population``
    drawn as ``start`` says (around ``previous_step`` for ``"previous_step"``), the energies
    evaluated in ``dtype`` (``evaluation_precision``); or, for ``method`` ``"minimum"``, the
    quadratic energy's own argmin mu(s) kept in the box, which no sampling approaches as closely (a
    search over many joints falls short of it), or a wells energy's centre: the heaviest well's, or
    with start ``"previous_step"`` the well of the previous step."""
    ones = _box(mean_step)
    if method == EXACT_MINIMUM:
        if not isinstance(energy, CLOSED_FORM):
            raise ValueError(
                f"inference '{EXACT_MINIMUM}' is the quadratic or wells energy's closed-form minimum; "
                f"{type(energy).__name__} has none (use importance_sampling or softmax_resampling)"
            )
        near = previous_step if start == "previous_step" else None
        with evaluation_precision(dtype, state.device):
            centre = energy.minimum(state, near).float()
        return torch.maximum(torch.minimum(centre, ones), -ones)
    candidates = first_population(
        state.shape[0], sampler.samples, mean_step, generator, start, previous_step, sampler.sigma
    )
    with evaluation_precision(dtype, state.device):
        return SEARCHES[method](energy, state, candidates, -ones, ones, sampler, generator)


@torch.no_grad()
def energy_minimum(
    energy: nn.Module, state: Tensor, mean_step: Tensor, sigma: float, shrink: float
) -> Tensor:
    """Where E(s, .) is lowest now (B, A): mu(s) of the quadratic energy or the heaviest well's centre
    of a wells energy (kept in the box), or a short Algorithm 2 (``MODEL_SEARCH``) over any other."""
    ones = _box(mean_step)
    if isinstance(energy, CLOSED_FORM):
        return torch.maximum(torch.minimum(energy.minimum(state), ones), -ones)
    start = first_population(state.shape[0], MODEL_SEARCH.samples, mean_step)
    return importance_sampling(
        energy, state, start, -ones, ones, replace(MODEL_SEARCH, sigma=sigma, shrink=shrink)
    )
