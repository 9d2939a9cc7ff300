"""A robot card's collision model: its URDF's collision geometry and the floor the card declares,
built once per card and process (what retargeting, the collision guard and the evaluators check)."""

from __future__ import annotations

import functools
import warnings

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.collision import CollisionModel


@functools.lru_cache(maxsize=16)
def collision_model(card: RobotCard) -> CollisionModel | None:
    """The card's collision model (its URDF's collision geometry and its floor), or None for the
    human arm models, which have no body to collide with. Built once per card and process: the
    pair screening samples hundreds of configurations, and a dataset retargets every episode."""
    if card.human_spec is not None:
        return None
    try:
        return CollisionModel(card.model, card_floor(card), card.home_q)
    except RobotModelError as err:
        warnings.warn(f"{card.name}: no collision checks: {err}", stacklevel=2)
        return None


def card_floor(card: RobotCard) -> float | None:
    """Height (m, base frame) of the floor or table the robot stands on, if its card declares one."""
    floor = getattr(card, "floor", None)
    return None if floor is None else float(floor)
