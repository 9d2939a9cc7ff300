"""Continuous joint-angle sequences from per-frame closed-form values of varying reliability.

A closed-form angle near a singular posture is dominated by noise (it is undetermined at the
posture itself). Each frame carries a conditioning c: the sine of its distance to the singular
posture, which is also the lever of the angle on the fitted direction (an angle error d moves the
direction by about c sin d). Given a band (low, high) of c:

- frames with c >= high keep their own value (up to whole turns): the fit there is exact;
- the others (a passage near the singular posture) get the angle minimising

      sum_t b(c_t) rho_t(x_t) + sum_t w_t (x_t - x_{t-1})^2,

  rho_t the squared direction error of frame t given the angle, b 0 below low (noise), rising from
  1 to exact across the band, w_t the step weight, raised where a step exceeds its bound;
- the whole turns come from the anchor frames (c halfway into the band or more, and before the
  first and after the last of them any frame at low or above, so a sequence that ends near the
  singular posture past it is not held at its value from the other side): unwrapped by
  nearest turns, and per stretch of anchors shifted by the whole turns that keep a penalty (the
  joint limits) least, by dynamic programming, so a passage is crossed the short way round unless
  that leaves the limits. Passages start as the interpolation between their anchors.

Gauss-Newton steps (tridiagonal normal equations, O(T)) then refine the passages.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import solveh_banded

EXACT_WEIGHT = 1e12  # the weight of a frame whose own value is kept
PRIOR_WEIGHT = 1e-9  # keeps the normal equations regular where no frame determines the angle
GAUSS_NEWTON_STEPS = 30  # and up to MAX_GAUSS_NEWTON_STEPS while a step bound is exceeded
MAX_GAUSS_NEWTON_STEPS = 100
MAX_EDGE_WEIGHT = 1e8  # the largest weight a bounded step is given
MAX_STEP_RAD = 0.5  # per Gauss-Newton step and frame
TURN_CHOICES = 3  # whole periods tried either way, per stretch of anchors
ANCHOR_SHARE = 0.5  # anchors: frames at least this share of the way into the band
# Cost of turning across a passage, per radian, against the penalty (rad outside the limits, summed over frames).
ROTATION_COST = 0.1


def blend_weights(conditioning: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """b(c): 0 below ``band[0]`` (the frame's value is noise), rising from 1 across the band, exact
    from ``band[1]`` on."""
    low, high = band
    ramp = np.clip((conditioning - low) / (high - low), 0.0, 1.0)
    with np.errstate(divide="ignore"):
        weight = 1.0 / (1.0 - ramp**2) ** 2
    return np.where(conditioning < low, 0.0, np.minimum(weight, EXACT_WEIGHT))


def anchor_level(band: tuple[float, float]) -> float:
    """The conditioning from which a frame's value decides the whole turns of the sequence."""
    return band[0] + ANCHOR_SHARE * (band[1] - band[0])


def _residual(offset: np.ndarray, conditioning: np.ndarray, half_turn: bool) -> tuple[np.ndarray, np.ndarray]:
    """(residual, derivative) of the direction error for an angle ``offset`` from the frame's value.

    ``half_turn``: the angle plus pi fits as well (the chain has a branch there), error c sin d.
    Otherwise past a quarter turn the error stops growing: the next angle of the chain would have to
    change sign (bend the elbow backwards), stays at its limit, and the error is c whatever this angle.
    """
    if half_turn:
        return conditioning * np.sin(offset), conditioning * np.cos(offset)
    d = (offset + np.pi) % (2 * np.pi) - np.pi
    near = np.abs(d) < np.pi / 2
    residual = np.where(near, conditioning * np.sin(d), conditioning * np.sign(d))
    return residual, np.where(near, conditioning * np.cos(d), 0.0)


def _shift_order(count: int) -> np.ndarray:
    """0, -1, 1, -2, 2, ...: whole periods tried, the smallest first (ties keep the smaller)."""
    return np.array([0] + [k * sign for k in range(1, count + 1) for sign in (-1, 1)], dtype=float)


def _choose_shifts(
    segment_costs: np.ndarray, deltas: np.ndarray, shifts: np.ndarray, period: float
) -> np.ndarray:
    """Whole-period shift per stretch (dynamic programming over the stretches): the least sum of
    the stretches' penalties and ROTATION_COST x the turn across each passage between them."""
    total = segment_costs[0].copy()
    back = []
    for i in range(1, segment_costs.shape[0]):
        turn = ROTATION_COST * np.abs(deltas[i - 1] + (shifts[None, :] - shifts[:, None]) * period)
        candidates = total[:, None] + turn
        best = np.argmin(candidates, axis=0)
        back.append(best)
        total = candidates[best, np.arange(shifts.size)] + segment_costs[i]
    chosen = [int(np.argmin(total))]
    for best in reversed(back):
        chosen.append(int(best[chosen[-1]]))
    return shifts[np.array(chosen[::-1])]


def _anchor_frames(conditioning: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """Frames whose values decide the whole turns: those at :func:`anchor_level` or above, and
    beyond the first and last of them (or everywhere, where none is) the frames that carry the
    angle at all, so a sequence that ends or starts near the singular posture, past it, is not
    held at the value it had on the other side."""
    carries, strong = conditioning >= band[0], conditioning >= anchor_level(band)
    if not strong.any():
        return np.flatnonzero(carries)
    first, last = np.flatnonzero(strong)[[0, -1]]
    frames = np.arange(conditioning.size)
    return np.flatnonzero(strong | (carries & ((frames < first) | (frames > last))))


def anchored_unwrap(
    values: np.ndarray,
    conditioning: np.ndarray,
    band: tuple[float, float],
    period: float,
    rest: float,
    penalty: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """The anchor frames (:func:`_anchor_frames`) unwrapped by nearest ``period``, the frames
    between them interpolated (held before the first and after the last); ``rest`` where no frame
    reaches ``band[0]``.

    ``penalty`` (per frame, of a candidate sequence, e.g. its distance outside the joint limits)
    lets each stretch of consecutive anchor frames take the whole number of periods that keeps the
    penalty plus ROTATION_COST x the turn across each passage least: a passage is crossed the long
    way round when the short way leaves the limits.
    """
    frames = np.arange(values.size)
    index = _anchor_frames(conditioning, band)
    shifts = _shift_order(TURN_CHOICES)
    if index.size == 0:
        base = np.full(values.size, float(rest))
        if penalty is None:
            return base
        return base + period * shifts[int(np.argmin([penalty(base + k * period).sum() for k in shifts]))]
    anchors = np.unwrap(values[index], period=period)
    if penalty is not None:
        starts = np.flatnonzero(np.diff(index, prepend=-2) > 1)
        base = np.interp(frames, index, anchors)
        segment_costs = np.column_stack(
            [np.add.reduceat(penalty(base + k * period)[index], starts) for k in shifts]
        )
        deltas = anchors[starts[1:]] - anchors[starts[1:] - 1]
        chosen = _choose_shifts(segment_costs, deltas, shifts, period)
        anchors = anchors + period * np.repeat(chosen, np.diff(np.append(starts, index.size)))
    return np.interp(frames, index, anchors)


def _solve_tridiagonal(diagonal: np.ndarray, edge_weight: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve (diag + L_w) x = rhs, L_w the Laplacian of the path graph with edge weights (T - 1,)."""
    banded = np.zeros((2, diagonal.size))
    banded[0, 1:] = -edge_weight
    banded[1] = diagonal + PRIOR_WEIGHT
    banded[1, 1:] += edge_weight
    banded[1, :-1] += edge_weight
    return solveh_banded(banded, rhs)


def continuous_angle(
    values: np.ndarray,
    conditioning: np.ndarray,
    band: tuple[float, float],
    step_weight: float,
    half_turn: bool,
    rest: float = 0.0,
    max_step: np.ndarray | None = None,
    penalty: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """One continuous angle sequence from closed-form ``values`` and their ``conditioning`` (see the
    module docstring); frames at or above ``band[1]`` keep their value up to whole turns (half turns
    with ``half_turn``); ``rest`` is taken where no frame determines the angle.

    ``max_step`` (T - 1,) bounds the step into each frame outside the exact frames: where a step
    exceeds it, the weight of that step is raised until it does not (iteratively reweighted).
    ``penalty``: per frame, chooses the whole turns (see :func:`anchored_unwrap`).
    """
    exact = conditioning >= band[1]
    x = anchored_unwrap(values, conditioning, band, np.pi if half_turn else 2 * np.pi, rest, penalty)
    if exact.all() or values.size < 2:
        return x
    weight = blend_weights(conditioning, band)
    edge_weight = np.full(values.size - 1, float(step_weight))
    for iteration in range(MAX_GAUSS_NEWTON_STEPS):
        residual, derivative = _residual(x - values, conditioning, half_turn)
        flow = edge_weight * np.diff(x)
        gradient = weight * derivative * residual
        gradient[:-1] -= flow
        gradient[1:] += flow
        step = np.clip(
            _solve_tridiagonal(weight * derivative**2, edge_weight, -gradient), -MAX_STEP_RAD, MAX_STEP_RAD
        )
        x = x + step
        if max_step is not None:
            excess = np.abs(np.diff(x)) / max_step
            if (excess > 1.0).any():
                edge_weight = np.minimum(
                    edge_weight * np.where(excess > 1.0, 2.0 * excess**2, 1.0), MAX_EDGE_WEIGHT
                )
                continue
        if np.abs(step).max() < 1e-10 or iteration >= GAUSS_NEWTON_STEPS:
            break
    return x


def limit_distance(angles: np.ndarray, limits: tuple[float, float]) -> np.ndarray:
    """Per entry: how far (rad) ``angles`` lie outside ``limits``."""
    return np.maximum(limits[0] - angles, 0.0) + np.maximum(angles - limits[1], 0.0)


def wrapped_limit_distance(angles: np.ndarray, limits: tuple[float, float]) -> np.ndarray:
    """Per entry: how far the nearest whole-turn copy of each angle lies outside ``limits``."""
    return np.minimum.reduce([limit_distance(angles + k * 2 * np.pi, limits) for k in (-1, 0, 1)])


def limit_violation(angles: np.ndarray, limits: tuple[float, float]) -> float:
    """Total distance (rad) of ``angles`` outside ``limits``."""
    return float(np.sum(limit_distance(angles, limits)))


def best_turn(angles: np.ndarray, limits: tuple[float, float], period: float = 2 * np.pi) -> np.ndarray:
    """``angles`` shifted by the whole number of ``period`` that leaves the least outside ``limits``
    (ties: the one whose median is nearest the middle of the range)."""
    centre = 0.5 * (limits[0] + limits[1])
    base = round((centre - float(np.median(angles))) / period)
    candidates = [angles + (base + k) * period for k in (-1, 0, 1)]
    scores = [(limit_violation(c, limits), abs(float(np.median(c)) - centre)) for c in candidates]
    return candidates[min(range(3), key=lambda i: scores[i])]
