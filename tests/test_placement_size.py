"""How the trajectory IMK chooses the size of a target path the arm cannot draw where it lies."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_xekbc.errors import ParameterError
from lerobot_xekbc.kinematics.trajectory import TrajectoryIMKParams
from lerobot_xekbc.kinematics.trajectory.solver import TrajectorySolution, choose_size, comfortable_shift
from lerobot_xekbc.kinematics.trajectory.state import Placement


def candidate(size: float, shape: float, touching: int = 0) -> TrajectorySolution:
    return TrajectorySolution(
        q=np.zeros((2, 1)),
        scale=size,
        offset=np.zeros(3),
        iterations=1,
        converged=True,
        cost=0.0,
        projection=0.0,
        seconds=0.0,
        shape_error=shape,
        touching_frames=touching,
        sizes_tried=(size,),
    )


def test_the_largest_size_drawn_within_the_tolerance_out_of_contact_wins() -> None:
    tried = [
        candidate(1.0, 0.4),
        candidate(0.7, 0.09, touching=3),
        candidate(0.5, 0.08),
        candidate(0.35, 0.01),
    ]
    assert choose_size(tried, 0.10).sizes_tried == (0.5,)


def test_without_a_size_within_the_tolerance_the_best_shape_out_of_contact_wins() -> None:
    tried = [candidate(1.0, 0.4), candidate(0.7, 0.05, touching=2), candidate(0.5, 0.3), candidate(0.35, 0.2)]
    assert choose_size(tried, 0.10).sizes_tried == (0.35,)


def test_when_every_size_touches_the_fewest_contacts_win() -> None:
    tried = [
        candidate(1.0, 0.4, touching=9),
        candidate(0.7, 0.05, touching=2),
        candidate(0.5, 0.01, touching=4),
    ]
    assert choose_size(tried, 0.10).sizes_tried == (0.7,)


def test_a_free_scale_never_shrinks_the_path_below_its_floor() -> None:
    placement = Placement(np.zeros(3), scale=0.5, free=True, min_scale=0.4)
    assert placement.stepped(np.array([-0.3, 0.0, 0.0, 0.0])).scale == pytest.approx(0.4)
    assert placement.stepped(np.array([0.2, 0.0, 0.0, 0.0])).scale == pytest.approx(0.7)


@pytest.mark.parametrize("sizes", [(0.7, 1.0), (0.0,), (-0.5,), (True,)])
def test_sizes_outside_the_unit_interval_are_refused(sizes: tuple) -> None:
    with pytest.raises(ParameterError, match="shrink_scales"):
        TrajectoryIMKParams(shrink_scales=sizes)


def test_a_shrunk_path_is_centred_in_front_of_the_shoulder_toward_where_it_lay() -> None:
    shoulder, reach = np.array([0.0, 0.0, 0.5]), 1.0
    centre = np.array([0.1, 0.1, -0.2])  # low, beside the base column
    placed = centre + comfortable_shift(centre, shoulder, reach, 0.6)
    np.testing.assert_allclose(placed, [0.6 / np.sqrt(2), 0.6 / np.sqrt(2), 0.5])
    above = np.array([0.0, 0.0, 0.1])  # right below the shoulder: straight ahead
    np.testing.assert_allclose(above + comfortable_shift(above, shoulder, reach, 0.6), [0.6, 0.0, 0.5])
