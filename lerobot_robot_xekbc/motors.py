"""A card's motors as LeRobot names them, and their values from and to the simulated joints.

With a ``[lerobot]`` table the features are ``<motor>.pos`` in LeRobot's order and units (the
conversion is ``lerobot_xekbc.kinematics.lerobot_units``, the one boundary between chain angles and
LeRobot values); without one they are the chain joints' names in rad, as the card's datasets name
them. A gripper motor maps its closed..open values linearly onto the URDF joint of the same name,
closed at the joint's lower limit, when the URDF has that joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.lerobot_units import card_units, gripper_value


@dataclass(frozen=True)
class GripperRange:
    """The gripper joint's limits (rad) and the gripper motor's closed and open values."""

    lower: float
    upper: float
    closed: float
    opened: float

    def to_joint(self, value: float) -> float:
        """Joint angle (rad) of a gripper value, clipped into the closed..open range."""
        share = (value - self.closed) / (self.opened - self.closed)
        return self.lower + float(np.clip(share, 0.0, 1.0)) * (self.upper - self.lower)

    def to_value(self, angle: float) -> float:
        """Gripper value of a joint angle (rad)."""
        share = (angle - self.lower) / (self.upper - self.lower)
        return self.closed + share * (self.opened - self.closed)


class MotorMap:
    """Feature names of a card's robot and the conversion of their values from and to chain angles."""

    def __init__(self, card: RobotCard) -> None:
        self.card = card
        self.spec = card.lerobot
        model = card.model
        if self.spec is None:
            self.names: list[str] = list(model.joint_names)
            self.arm_names = list(self.names)
            self.gripper_name: str | None = None
            self.order = list(range(model.dof))
        else:
            self.names = self.spec.feature_names
            self.arm_names = [f"{m}.pos" for m in self.spec.arm_motors]
            self.gripper_name = None if self.spec.gripper is None else f"{self.spec.gripper}.pos"
            self.order = card.lerobot_order or []
        self.conversion = card_units(card)  # the one conversion its datasets use
        self.units = self.conversion.label

    @property
    def gripper_joint(self) -> str | None:
        """The URDF joint the gripper motor would drive (the motor's name), if there is a gripper."""
        return None if self.spec is None else self.spec.gripper

    @property
    def gripper_rest(self) -> float:
        """The gripper's value before any action (the card's resting value)."""
        return 0.0 if self.spec is None else self.spec.gripper_rest

    def gripper_range(self, lower: float, upper: float) -> GripperRange:
        """The gripper's mapping onto a joint with these limits (rad)."""
        assert self.spec is not None
        return GripperRange(lower, upper, self.spec.gripper_closed, self.spec.gripper_open)

    def clip_gripper(self, value: float) -> float:
        """A gripper value kept inside the closed..open range (as LeRobot's 0..100 gripper is)."""
        assert self.spec is not None
        opening = (value - self.spec.gripper_closed) / (self.spec.gripper_open - self.spec.gripper_closed)
        return float(gripper_value(np.array([opening]), self.spec, 1)[0])

    def arm_values(self, q: np.ndarray) -> np.ndarray:
        """Arm motor values (LeRobot units, ``arm_names`` order) of chain angles ``q`` (rad)."""
        return self.conversion.from_chain(np.asarray(q, float))[self.conversion.arm_columns]

    def chain_angles(self, arm: np.ndarray) -> np.ndarray:
        """Chain angles (rad) of arm motor values (``arm_names`` order)."""
        values = np.zeros(self.conversion.size)
        values[self.conversion.arm_columns] = np.asarray(arm, float)
        return self.conversion.to_chain(values)
