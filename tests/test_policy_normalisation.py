"""The policy's normaliser: fitted from LeRobot-style statistics, it maps the data inside its ranges
and back, and clips targets to the joint limits."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_xekbc.policy import JointStepNormaliser, fit_statistics
from lerobot_xekbc.policy.normalisation import STEP_STATS, VELOCITY_STATS, StatisticsError

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_subnormal=False, width=32)


@settings(max_examples=40, deadline=None)
@given(
    low=st.lists(finite, min_size=1, max_size=6),
    width=st.floats(0.0, 2.0, allow_subnormal=False),
    step=st.floats(0.001, 0.2, allow_subnormal=False),
    noise=st.floats(0.0, 0.03, allow_subnormal=False),
    margin=st.floats(0.0, 0.1, allow_subnormal=False),
    seed=st.integers(0, 2**16),
)
def test_the_data_lies_inside_the_normalised_box_and_comes_back(
    low: list[float], width: float, step: float, noise: float, margin: float, seed: int
) -> None:
    """States within the dataset's range normalise into [-1, 1] (moved by up to 3 noise standard
    deviations, into the margin that adds); steps within the data's, widened by 3 noise standard
    deviations, into [-1, 1] and back to themselves; the velocity keeps its sign."""
    dof = len(low)
    lower = np.asarray(low, np.float32)
    upper = lower + np.float32(width)
    stats = {
        "observation.state": {"min": lower, "max": upper},
        STEP_STATS: {"min": np.full(dof, -step), "max": np.full(dof, step), "mean": np.zeros(dof)},
        VELOCITY_STATS: {"min": np.full(dof, -step), "max": np.full(dof, step)},
    }
    normaliser = JointStepNormaliser(fit_statistics(stats, dof, noise, margin))
    generator = torch.Generator().manual_seed(seed)
    unit = torch.rand((64, dof), generator=generator, dtype=torch.float64).float()
    q = torch.as_tensor(lower) + unit * torch.as_tensor(upper - lower)
    assert (normaliser.position(q).abs() <= 1 + 1e-4).all()
    shifted = q + (3 * noise) * (2 * torch.rand((64, dof), generator=generator) - 1)
    half_span = (normaliser.statistics.state_high - normaliser.statistics.state_low) / 2
    assert (normaliser.position(shifted).abs() <= 1 + 3 * noise / half_span + 1e-4).all()
    steps = (2 * torch.rand((64, dof), generator=generator) - 1) * (step + 3 * noise)
    normalised = normaliser.step(steps)
    assert (normalised.abs() <= 1 + 1e-4).all()
    assert torch.allclose(normaliser.unstep(normalised), steps, atol=1e-5)
    velocity = normaliser.velocity(q + steps, q)
    assert (velocity * steps >= 0).all()
    assert torch.allclose(
        normaliser.scaled_position(q + steps) - normaliser.scaled_position(q), velocity, atol=1e-3
    )


def test_targets_are_clipped_to_the_joint_and_speed_limits_only_where_they_are_known() -> None:
    from lerobot_xekbc.policy.normalisation import JointStepStatistics

    inf = float("inf")
    statistics = JointStepStatistics(
        *(torch.zeros(2) for _ in range(6)),
        joint_lower=torch.tensor([-0.5, -inf]),
        joint_upper=torch.tensor([0.5, inf]),
        step_limit=torch.tensor([inf, 0.1]),
    )
    normaliser = JointStepNormaliser(statistics)
    far = torch.tensor([[2.0, 2.0], [-2.0, -2.0]])
    assert torch.equal(normaliser.clip(far), torch.tensor([[0.5, 2.0], [-0.5, -2.0]]))
    assert torch.equal(normaliser.clip_step(far), torch.tensor([[2.0, 0.1], [-2.0, -0.1]]))
    assert statistics.knows_joint_limits
    older = {k: v for k, v in statistics.state_dict().items() if k != "step_limit"}
    assert torch.isinf(JointStepStatistics.from_state_dict(older).step_limit).all()


def test_statistics_without_the_state_or_of_another_size_are_refused() -> None:
    with pytest.raises(StatisticsError, match="no 'observation.state' 'min'"):
        fit_statistics({"action": {"min": [0.0]}}, 1, 0.01, 0.05)
    with pytest.raises(StatisticsError, match="'observation.state' statistics have 2 entries, the policy 3"):
        fit_statistics({"observation.state": {"min": [0.0, 0.0], "max": [1.0, 1.0]}}, 3, 0.01, 0.05)
