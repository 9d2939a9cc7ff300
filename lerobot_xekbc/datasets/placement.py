"""A robot outside a cross-embodiment dataset's set, placed in that dataset's shared joint layout.

The robot's joint matrix is aligned to the layout's reference robot as the merged dataset aligned
every robot of its set (eqs. 13-20, ``kinematics.alignment``). A robot with no more units than the
layout gets virtual units and every joint an entry. A robot with more has units the layout cannot
hold: ``align`` keeps the units that share the most joint slots with the layout, and the joints of
the other units have no entry (``free``); whoever drives the robot holds them still.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.datasets.reader import DatasetError, embodiment_vector, shared_vector
from lerobot_xekbc.kinematics.alignment import best_real_rows
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix


@dataclass(frozen=True)
class PlacedRobot:
    """Where a robot the dataset has no episodes of sits in its shared vector."""

    name: str
    joint_names: tuple[str, ...]
    placed: tuple[int, ...]  # chain joints that have an entry
    indices: tuple[int, ...]  # their entries of the shared vector
    free: tuple[int, ...]  # chain joints without one
    size: int
    embodiment: np.ndarray  # (E,): no id among the set's (zeros), its aligned K, its limits per entry

    @property
    def mask(self) -> np.ndarray:
        """(size,) True where the robot has a joint."""
        mask = np.zeros(self.size, dtype=bool)
        mask[list(self.indices)] = True
        return mask

    def shared(self, q: np.ndarray) -> np.ndarray:
        """Shared vectors (..., size) of chain angles (..., dof); free joints are left out."""
        return shared_vector(np.asarray(q)[..., list(self.placed)], self.indices, self.size)

    def joints(self, shared: np.ndarray, hold: np.ndarray) -> np.ndarray:
        """Chain angles (..., dof): the placed joints from ``shared``, the free ones from ``hold``."""
        q = np.array(np.broadcast_to(hold, (*np.shape(shared)[:-1], len(self.joint_names))), dtype=float)
        q[..., list(self.placed)] = np.asarray(shared)[..., list(self.indices)]
        return q


def place_robot(cross_embodiment: dict, card: RobotCard, where: str = "the dataset") -> PlacedRobot:
    """``card``'s robot in the shared layout of a merged dataset's ``cross_embodiment`` entry."""
    robots = cross_embodiment.get("robots") or {}
    reference = robots.get(cross_embodiment.get("reference_robot"))
    if reference is None:
        raise DatasetError(f"{where}: cross_embodiment names no reference robot of its layout")
    layout = JointMatrix(
        np.asarray(reference["aligned_joint_matrix"], dtype=int), tuple(reference["joint_names"])
    )
    own = card.K
    if own.units > layout.units:
        kept, _ = best_real_rows(layout, own)  # the robot's units that take the layout's places
    else:
        kept, _ = best_real_rows(own, layout)  # the layout's units the robot's units take
    placed, indices = [], []
    for joint, (unit, axis) in enumerate(own.slots):
        if own.units > layout.units:
            if unit in kept:
                placed.append(joint)
                indices.append(kept.index(unit) * 3 + axis)
        else:
            placed.append(joint)
            indices.append(kept[unit] * 3 + axis)
    aligned = np.zeros((layout.units, 3), dtype=int)
    for (unit, axis), index in zip((own.slots[j] for j in placed), indices, strict=True):
        aligned[index // 3, axis] = own.K[unit, axis]
    size = layout.units * 3
    free = tuple(j for j in range(own.dof) if j not in placed)
    model = card.model
    lower, upper = np.asarray(model.lower, float)[placed], np.asarray(model.upper, float)[placed]
    body = embodiment_vector(
        None, len(robots), aligned, tuple(indices), lower, upper
    )  # none of the set's ids
    return PlacedRobot(card.name, tuple(model.joint_names), tuple(placed), tuple(indices), free, size, body)
