"""The one place where chain angles (rad, URDF convention) become LeRobot motor values and back.

``degrees`` and ``radians`` count from each arm motor's zero (the chain angle at which the
calibrated motor reads 0: the middle of its range, which is the SO-101 URDF's zero);
``range_m100_100`` maps the joint limits onto -100..100 as LeRobot maps a calibrated range. The
gripper value is the fraction of the gripper's opening (0 closed, 1 open) on its closed..open range.
``DatasetUnits`` says which of these a dataset's ``observation.state`` / ``action`` hold (read from its
``meta/xekbc.json`` or a card) and converts between them and the chain angles: the policy, the
simulator and the env convert there and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.lerobot_spec import LeRobotSpec, read_lerobot_table

if TYPE_CHECKING:
    from lerobot_xekbc.kinematics.cards import RobotCard


def _zero(spec: LeRobotSpec) -> np.ndarray:
    return np.zeros(len(spec.joints)) if spec.zero is None else np.asarray(spec.zero, float)


def arm_to_lerobot(
    q: np.ndarray, spec: LeRobotSpec, order: list[int], lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """(T, arm motors) LeRobot values of chain angles ``q`` (T, dof); ``order`` indexes each arm
    motor's joint in the chain, ``lower``/``upper`` are the chain's limits (rad)."""
    q = np.asarray(q, float)[:, order]
    if spec.units == "range_m100_100":
        lo, hi = np.asarray(lower, float)[order], np.asarray(upper, float)[order]
        return 200.0 * (q - lo) / (hi - lo) - 100.0
    relative = q - _zero(spec)
    return np.degrees(relative) if spec.units == "degrees" else relative


def arm_from_lerobot(
    values: np.ndarray, spec: LeRobotSpec, order: list[int], lower: np.ndarray, upper: np.ndarray
) -> np.ndarray:
    """(T, dof) chain angles of LeRobot arm values (T, arm motors): the inverse of :func:`arm_to_lerobot`."""
    values = np.asarray(values, float)
    if spec.units == "range_m100_100":
        lo, hi = np.asarray(lower, float)[order], np.asarray(upper, float)[order]
        chain_order = lo + (values + 100.0) * (hi - lo) / 200.0
    else:
        relative = np.radians(values) if spec.units == "degrees" else values
        chain_order = relative + _zero(spec)
    q = np.zeros_like(chain_order)
    q[:, order] = chain_order
    return q


def gripper_value(opening: np.ndarray | None, spec: LeRobotSpec, frames: int) -> np.ndarray:
    """(frames,) gripper motor values: ``opening`` (0 closed .. 1 open, per frame) on the gripper's
    range, or ``gripper_rest`` on every frame when there is no opening (no hand keypoints)."""
    if opening is None:
        return np.full(frames, spec.gripper_rest)
    opening = np.clip(np.asarray(opening, float), 0.0, 1.0)
    return spec.gripper_closed + opening * (spec.gripper_open - spec.gripper_closed)


def lerobot_values(
    q: np.ndarray,
    spec: LeRobotSpec,
    order: list[int],
    lower: np.ndarray,
    upper: np.ndarray,
    opening: np.ndarray | None = None,
) -> np.ndarray:
    """(T, motors) every motor's value in LeRobot's order and units, the gripper's from ``opening``."""
    arm = arm_to_lerobot(q, spec, order, lower, upper)
    out = np.zeros((len(arm), len(spec.motors)))
    arm_columns = [i for i, m in enumerate(spec.motors) if m != spec.gripper]
    out[:, arm_columns] = arm
    if spec.gripper is not None:
        out[:, spec.motors.index(spec.gripper)] = gripper_value(opening, spec, len(arm))
    return out


# --------------------------------------------------------------------------- a dataset's units
@dataclass(frozen=True)
class DatasetUnits:
    """What the entries of a dataset's ``observation.state`` and ``action`` are, and the one
    conversion between them and the chain's joint angles (rad, URDF convention).

    ``spec`` None: the entries are the chain angles themselves (URDF joint names, rad). Otherwise
    they are LeRobot's ``<motor>.pos`` values of the ``[lerobot]`` table (arm motors in its units,
    the gripper motor on its closed..open range). ``lower``/``upper``/``velocity`` are the chain's
    limits (rad, rad/s; infinite where unknown); ``order`` indexes each arm motor's chain joint.
    """

    names: tuple[str, ...]
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    spec: LeRobotSpec | None = None
    order: tuple[int, ...] = ()

    @property
    def size(self) -> int:
        """Entries of ``observation.state`` / ``action``."""
        return len(self.names)

    @property
    def dof(self) -> int:
        """Chain joints."""
        return len(self.joint_names)

    @property
    def radians(self) -> bool:
        """Whether the entries are the chain angles themselves."""
        return self.spec is None

    @property
    def label(self) -> str:
        """The units in a word: ``radians`` for URDF angles, else the ``[lerobot]`` table's."""
        return "radians" if self.spec is None else self.spec.units

    @property
    def gripper_index(self) -> int | None:
        """The entry of the gripper motor (no chain joint of its own), or None."""
        if self.spec is None or self.spec.gripper is None:
            return None
        return self.spec.motors.index(self.spec.gripper)

    @property
    def arm_columns(self) -> list[int]:
        """The entries that drive chain joints, in LeRobot's motor order."""
        if self.spec is None:
            return list(range(self.size))
        return [i for i, m in enumerate(self.spec.motors) if m != self.spec.gripper]

    def gripper_range(self) -> tuple[float, float]:
        """(low, high) of the gripper motor's values."""
        spec = self.spec
        if spec is None or spec.gripper is None:
            raise ValueError("these units have no gripper")
        return min(spec.gripper_closed, spec.gripper_open), max(spec.gripper_closed, spec.gripper_open)

    def from_chain(self, q: np.ndarray, gripper: np.ndarray | float | None = None) -> np.ndarray:
        """The dataset's values of chain angles ``q`` ((dof,) or (T, dof)); the gripper entry is
        ``gripper`` (in its own units) or the table's ``gripper_rest``."""
        q = np.asarray(q, float)
        if self.spec is None:
            return q.copy()
        rows = np.atleast_2d(q)
        out = np.zeros((len(rows), self.size))
        out[:, self.arm_columns] = arm_to_lerobot(rows, self.spec, list(self.order), self.lower, self.upper)
        if self.gripper_index is not None:
            out[:, self.gripper_index] = self.spec.gripper_rest if gripper is None else gripper
        return out[0] if q.ndim == 1 else out

    def to_chain(self, values: np.ndarray) -> np.ndarray:
        """Chain angles (rad) of dataset values ((size,) or (T, size)); the gripper entry has no
        chain joint and is dropped (``gripper_of`` reads it)."""
        values = np.asarray(values, float)
        if self.spec is None:
            return values.copy()
        rows = np.atleast_2d(values)
        q = arm_from_lerobot(rows[:, self.arm_columns], self.spec, list(self.order), self.lower, self.upper)
        return q[0] if values.ndim == 1 else q

    def gripper_of(self, values: np.ndarray) -> np.ndarray | None:
        """The gripper entry of dataset values ((size,) or (T, size)), or None without a gripper."""
        index = self.gripper_index
        return None if index is None else np.asarray(values, float)[..., index]

    def per_radian(self) -> np.ndarray:
        """(size,) dataset units per radian of each entry's chain joint: how a quantity stated in
        rad (a noise, an offset) reads in the dataset. The gripper, which has no joint, takes one
        radian as its whole closed..open range (0.01 rad -> 1 of LeRobot's 0..100)."""
        if self.spec is None:
            return np.ones(self.size)
        if self.spec.units == "degrees":
            arm = np.full(self.dof, 180.0 / np.pi)
        elif self.spec.units == "radians":
            arm = np.ones(self.dof)
        else:
            order = list(self.order)
            arm = 200.0 / (np.asarray(self.upper, float)[order] - np.asarray(self.lower, float)[order])
        out = np.zeros(self.size)
        out[self.arm_columns] = arm
        if self.gripper_index is not None:
            low, high = self.gripper_range()
            out[self.gripper_index] = high - low
        return out

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(size,) lower and upper limits of each entry in the dataset's units (the chain's position
        limits converted; the gripper's closed..open range; infinite where unknown)."""
        if self.spec is None:
            return np.asarray(self.lower, float).copy(), np.asarray(self.upper, float).copy()
        lower, upper = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        with np.errstate(invalid="ignore"):
            bounds = arm_to_lerobot(
                np.stack((self.lower, self.upper)), self.spec, list(self.order), self.lower, self.upper
            )
        lower[self.arm_columns], upper[self.arm_columns] = bounds.min(axis=0), bounds.max(axis=0)
        if self.gripper_index is not None:
            lower[self.gripper_index], upper[self.gripper_index] = self.gripper_range()
        return lower, upper

    def speed_limits(self) -> np.ndarray:
        """(size,) speed limits in dataset units per second (NaN for the gripper, whose speed the
        chain does not state)."""
        speed = np.full(self.size, np.nan)
        velocity = np.asarray(self.velocity, float)
        if self.spec is None:
            return velocity.copy()
        speed[self.arm_columns] = velocity[list(self.order)] * self.per_radian()[self.arm_columns]
        return speed


def _limit_list(values: object, count: int, fill: float) -> np.ndarray:
    """A JSON list of ``count`` numbers (None: unbounded) as floats, or all ``fill`` when absent."""
    if not isinstance(values, list) or len(values) != count:
        return np.full(count, fill)
    return np.array([fill if v is None else float(v) for v in values])


def dataset_units(provenance: dict, names: tuple[str, ...] | list[str], where: str) -> DatasetUnits:
    """The units of a dataset from its provenance (``meta/xekbc.json``: the ``lerobot`` table, the
    chain's ``joint_names`` and ``joint_limits``) and its ``observation.state`` names. A dataset
    without a ``lerobot`` table holds the chain angles (rad); ``where`` starts each error."""
    names = tuple(str(n) for n in names)
    table = provenance.get("lerobot")
    spec = None
    if table:
        spec = read_lerobot_table(
            {k: v for k, v in dict(table).items() if v is not None}, f"{where}: lerobot"
        )
        if list(names) != spec.feature_names:
            raise RobotModelError(
                f"{where}: observation.state names {list(names)} are not the lerobot table's "
                f"{spec.feature_names}"
            )
    stated = provenance.get("joint_names")
    joints = tuple(str(j) for j in stated) if stated else (spec.joints if spec is not None else names)
    if spec is None and len(joints) != len(names):
        raise RobotModelError(
            f"{where}: joint_names {list(joints)} do not match the {len(names)} observation.state entries"
        )
    limits = provenance.get("joint_limits") or {}
    order = tuple(spec.chain_order(joints, where)) if spec is not None else ()
    return DatasetUnits(
        names=names,
        joint_names=joints,
        lower=_limit_list(limits.get("lower"), len(joints), -np.inf),
        upper=_limit_list(limits.get("upper"), len(joints), np.inf),
        velocity=_limit_list(limits.get("velocity"), len(joints), np.inf),
        spec=spec,
        order=order,
    )


def card_units(card: RobotCard) -> DatasetUnits:
    """The units of a dataset built for ``card``: its ``[lerobot]`` values, or the chain's radians."""
    model = card.model
    spec = card.lerobot
    joints = tuple(model.joint_names)
    return DatasetUnits(
        names=joints if spec is None else tuple(spec.feature_names),
        joint_names=joints,
        lower=np.asarray(model.lower, float),
        upper=np.asarray(model.upper, float),
        velocity=np.asarray(model.velocity_limit, float),
        spec=spec,
        order=() if spec is None else tuple(card.lerobot_order),
    )
