"""How LeRobot names and scales a robot: the ``[lerobot]`` table of a robot card.

LeRobot's robot classes read and write ``<motor>.pos`` values in their own units (the SO follower:
degrees from the calibrated middle of each range, or -100..100 over it, and 0..100 for the
gripper). The table names the robot type, the motors in LeRobot's order, which chain joint each
arm motor drives, the units, and the gripper motor with its closed, open and resting values.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.validation import kind_of, number_problem, unknown_key_reason

UNITS = ("degrees", "radians", "range_m100_100")
# LeRobot's bimanual robots (bi_so_follower, ...): the arms in the order their features list them,
# each arm's features prefixed with its name and "_", and the robot named "bi_" + the arm's name.
BIMANUAL_ARMS = ("left", "right")
BIMANUAL_PREFIX = "bi_"
# LeRobot's RANGE_0_100 gripper: 0 at the calibrated minimum (closed), 100 at the maximum (open).
DEFAULT_GRIPPER_CLOSED = 0.0
DEFAULT_GRIPPER_OPEN = 100.0


@dataclass(frozen=True)
class LeRobotSpec:
    """A card's LeRobot naming and units.

    ``robot_type`` is the ``--robot.type`` choice (``so101_follower``); ``robot_name`` the robot
    class's ``name``, which ``lerobot-record`` writes as a dataset's ``robot_type`` (``so_follower``).
    ``motors`` are in LeRobot's order, the gripper motor among them; ``joints`` name the chain joint
    of each arm motor (the other motors, in order). ``zero`` is the chain angle (rad) at which each
    arm motor reads 0 in ``degrees`` and ``radians``; ``range_m100_100`` spans the joint limits.
    Without hand keypoints the gripper holds ``gripper_rest``.
    """

    robot_type: str
    robot_name: str
    motors: tuple[str, ...]
    joints: tuple[str, ...]
    units: str = "degrees"
    zero: tuple[float, ...] | None = None
    gripper: str | None = None
    gripper_closed: float = DEFAULT_GRIPPER_CLOSED
    gripper_open: float = DEFAULT_GRIPPER_OPEN
    gripper_rest: float = DEFAULT_GRIPPER_CLOSED

    @property
    def arm_motors(self) -> tuple[str, ...]:
        """The motors that drive chain joints, in LeRobot's order."""
        return tuple(m for m in self.motors if m != self.gripper)

    @property
    def feature_names(self) -> list[str]:
        """The ``observation.state`` / ``action`` names LeRobot's robot reads: ``<motor>.pos``."""
        return [f"{motor}.pos" for motor in self.motors]

    @property
    def bimanual_robot_name(self) -> str:
        """LeRobot's name of a pair of these arms (``bi_so_follower`` for ``so_follower``): LeRobot
        names each of its bimanual robots ``bi_`` and its arm's name, and registers it as that type."""
        return f"{BIMANUAL_PREFIX}{self.robot_name}"

    def bimanual_feature_names(self) -> list[str]:
        """The names LeRobot's bimanual robot reads and writes: every motor of the left arm, then of
        the right, each ``<arm>_<motor>.pos`` (``left_shoulder_pan.pos``, ..., ``right_gripper.pos``)."""
        return [f"{arm}_{name}" for arm in BIMANUAL_ARMS for name in self.feature_names]

    def chain_order(self, joint_names: tuple[str, ...] | list[str], where: str) -> list[int]:
        """Index into the chain of each arm motor's joint; every chain joint must be driven once."""
        names = list(joint_names)
        missing = [j for j in self.joints if j not in names]
        if missing:
            raise RobotModelError(
                f"{where}: '[lerobot]' names joints {missing} that are not in the chain {names}"
            )
        undriven = [j for j in names if j not in self.joints]
        if undriven:
            raise RobotModelError(
                f"{where}: '[lerobot]' drives no motor from the chain joints {undriven}; "
                "give one arm motor per chain joint"
            )
        return [names.index(j) for j in self.joints]

    def to_dict(self) -> dict:
        """The table as JSON-ready values (written into a dataset's provenance)."""
        return {
            "robot_type": self.robot_type,
            "robot_name": self.robot_name,
            "motors": list(self.motors),
            "joints": list(self.joints),
            "units": self.units,
            "zero": None if self.zero is None else list(self.zero),
            "gripper": self.gripper,
            "gripper_closed": self.gripper_closed,
            "gripper_open": self.gripper_open,
            "gripper_rest": self.gripper_rest,
        }


def _text(value: object, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise RobotModelError(f"{where} must be a non-empty string, not {kind_of(value)}")
    return value


def _names(value: object, where: str) -> tuple[str, ...]:
    need = "a non-empty list of distinct non-empty strings"
    if not isinstance(value, list) or not value:
        raise RobotModelError(f"{where} must be {need}, not {kind_of(value)}")
    for index, item in enumerate(value):
        if not isinstance(item, str) or not item.strip():
            raise RobotModelError(f"{where} must be {need}; item {index} is {kind_of(item)}")
    repeated = sorted({item for item in value if value.count(item) > 1})
    if repeated:
        raise RobotModelError(f"{where} must be {need}; {repeated} appear more than once")
    return tuple(value)


def _units(value: object, where: str) -> str:
    if value not in UNITS:
        raise RobotModelError(f"{where} must be one of {', '.join(UNITS)}, not {kind_of(value)}")
    return str(value)


def _angles(value: object, where: str) -> tuple[float, ...]:
    need = "a list of finite numbers (rad, one per arm motor)"
    if not isinstance(value, list) or not value:
        raise RobotModelError(f"{where} must be {need}, not {kind_of(value)}")
    for index, item in enumerate(value):
        if number_problem(item) is not None:
            raise RobotModelError(f"{where} must be {need}; item {index} is {kind_of(item)}")
    return tuple(float(v) for v in value)


def _value(value: object, where: str) -> float:
    problem = number_problem(value)
    if problem is not None:
        raise RobotModelError(f"{where} (the gripper motor's value in LeRobot's units) {problem}")
    return float(value)  # type: ignore[arg-type]


_KEYS = {
    "robot_type": _text,
    "robot_name": _text,
    "motors": _names,
    "joints": _names,
    "units": _units,
    "zero": _angles,
    "gripper": _text,
    "gripper_closed": _value,
    "gripper_open": _value,
    "gripper_rest": _value,
}
_REQUIRED = ("robot_type", "motors")


def read_lerobot_table(value: object, where: str) -> LeRobotSpec:
    """The ``[lerobot]`` table of a card, every key checked; ``where`` starts each error."""
    if not isinstance(value, dict):
        raise RobotModelError(
            f"{where} must be a table (robot_type, motors, units, ...), not {kind_of(value)}"
        )
    for key in value:
        if key not in _KEYS:
            raise RobotModelError(f"{where}: {unknown_key_reason(key, _KEYS)}")
    missing = [key for key in _REQUIRED if key not in value]
    if missing:
        raise RobotModelError(f"{where} lacks {', '.join(missing)}")
    v = {key: _KEYS[key](item, f"{where}.{key}") for key, item in value.items()}
    motors: tuple[str, ...] = v["motors"]
    gripper = v.get("gripper")
    if gripper is not None and gripper not in motors:
        raise RobotModelError(f"{where}.gripper '{gripper}' is not one of the motors {list(motors)}")
    arm = tuple(m for m in motors if m != gripper)
    if not arm:
        raise RobotModelError(f"{where}.motors names no arm motor besides the gripper")
    joints = v.get("joints", arm)
    if len(joints) != len(arm):
        raise RobotModelError(
            f"{where}.joints has {len(joints)} names for the {len(arm)} arm motors {list(arm)}"
        )
    zero = v.get("zero")
    if zero is not None and len(zero) != len(arm):
        raise RobotModelError(
            f"{where}.zero has {len(zero)} values for the {len(arm)} arm motors {list(arm)}"
        )
    closed = v.get("gripper_closed", DEFAULT_GRIPPER_CLOSED)
    opened = v.get("gripper_open", DEFAULT_GRIPPER_OPEN)
    if gripper is not None and closed == opened:
        raise RobotModelError(f"{where}: gripper_closed and gripper_open are both {closed:g}")
    rest = v.get("gripper_rest", closed)
    if gripper is not None and not min(closed, opened) <= rest <= max(closed, opened):
        raise RobotModelError(
            f"{where}.gripper_rest {rest:g} is outside the gripper's range {closed:g}..{opened:g}"
        )
    return LeRobotSpec(
        robot_type=v["robot_type"],
        robot_name=v.get("robot_name", v["robot_type"]),
        motors=motors,
        joints=tuple(joints),
        units=v.get("units", "degrees"),
        zero=zero,
        gripper=gripper,
        gripper_closed=closed,
        gripper_open=opened,
        gripper_rest=rest,
    )
