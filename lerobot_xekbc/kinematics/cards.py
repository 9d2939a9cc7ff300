"""Robot cards: one TOML file per embodiment naming its URDF, chain, home pose and optional K.

Cards live in ``configs/robots/<name>.toml``. A card's ``urdf`` is resolved against the bundled
``robots/`` folder first, then against the card's own folder, so users can keep cards beside their
own robot descriptions; ``example-robot-data:<path>`` names a file of the installed
example-robot-data package (``example-robot-data:robots/so_arm_description/urdf/so101.urdf``). Every key is checked against :data:`CARD_SCHEMA` (type, range, unknown
keys) when the card is read; the keys and what they refuse are listed in docs/errors.md.
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import JointMatrixError, RobotModelError
from lerobot_xekbc.kinematics.derive import derive_joint_matrix, explicit_joint_matrix
from lerobot_xekbc.kinematics.human_arm import HumanArmSpec, human_arm_model
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix
from lerobot_xekbc.kinematics.lerobot_spec import LeRobotSpec, read_lerobot_table
from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.resources import example_robot_data_dir, robot_cards_dir, robots_dir
from lerobot_xekbc.validation import (
    POSITIVE,
    Bound,
    closest_hint,
    kind_of,
    number_problem,
    unknown_key_reason,
)

HUMAN_CARD_ALIASES = {"human": "human_5dof"}
EXAMPLE_ROBOT_DATA = "example-robot-data:"  # a card's urdf inside the installed example-robot-data
# Card names become file and folder names (<name>.npz, dataset ids): no separators, no leading dot.
_PLAIN_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")
MAX_NAME_LENGTH = 100


def name_problem(name: str) -> str | None:
    """Why ``name`` cannot name an embodiment (it is used as a file name); None if it can."""
    if not _PLAIN_NAME.fullmatch(name):
        return (
            f"must be a plain name (letters, digits, '-', '_', '.', not starting with '.'), "
            f"not {kind_of(name)}"
        )
    if len(name) > MAX_NAME_LENGTH:
        return f"must be at most {MAX_NAME_LENGTH} characters long, not {len(name)}"
    return None


@dataclass(frozen=True)
class RobotCard:
    """What a command needs to know about one embodiment."""

    name: str
    urdf: Path
    base_link: str
    tip_link: str
    title: str = ""
    kind: str = "robot"
    home: tuple[float, ...] | None = None
    joint_matrix: tuple[tuple[int, ...], ...] | None = None
    paper_joint_matrix: tuple[tuple[int, ...], ...] | None = None
    source: str = ""
    forward: tuple[float, float, float] | None = None
    floor: float | None = None  # height (m) of the floor or table plane in the base frame; None: none
    acceleration_limits: tuple[tuple[str, float], ...] | None = None  # (joint, rad/s^2): URDFs state none
    lerobot: LeRobotSpec | None = None  # how LeRobot names and scales the robot; None: URDF names, rad
    card_path: Path | None = None
    human_spec: HumanArmSpec | None = field(default=None, compare=False)

    @property
    def where(self) -> str:
        """The card's file, or its name for a card built in Python (the start of every error)."""
        return str(self.card_path) if self.card_path is not None else f"robot card '{self.name}'"

    def __post_init__(self) -> None:
        where = self.where
        problem = (
            name_problem(self.name)
            if isinstance(self.name, str)
            else f"must be a string, not {kind_of(self.name)}"
        )
        if problem:
            raise RobotModelError(f"{where}: 'name' {problem}")
        if self.home is not None and not all(math.isfinite(v) for v in self.home):
            raise RobotModelError(f"{where}: 'home' must be finite angles, got {list(self.home)}")

    def checked(self) -> RobotCard:
        """This card after building its chain, home pose and joint matrix, so that their errors show now."""
        _ = self.home_q, self.K, self.acceleration_limit, self.lerobot_order
        return self

    @property
    def lerobot_order(self) -> list[int] | None:
        """Chain index of each LeRobot arm motor's joint (None for a card without ``[lerobot]``)."""
        if self.lerobot is None:
            return None
        return self.lerobot.chain_order(self.model.joint_names, self.where)

    @cached_property
    def model(self) -> RobotModel:
        """The chain model (built once per card)."""
        if self.human_spec is not None:
            return human_arm_model(self.human_spec)
        return RobotModel.from_urdf(self.urdf, self.base_link, self.tip_link, name=self.name)

    @cached_property
    def K(self) -> JointMatrix:
        """The card's explicit joint matrix if it has one, else the one derived from the URDF."""
        if self.joint_matrix is not None:
            try:
                return explicit_joint_matrix(self.model, np.array(self.joint_matrix))
            except JointMatrixError as err:
                raise JointMatrixError(
                    f"{self.where}: 'joint_matrix' does not fit the chain: {err}"
                ) from None
        return derive_joint_matrix(self.model)

    @property
    def acceleration_limit(self) -> np.ndarray | None:
        """Acceleration limits (rad/s^2) in chain order, inf for joints the card leaves out; None
        when the card states none."""
        if not self.acceleration_limits:
            return None
        names = list(self.model.joint_names)
        out = np.full(len(names), np.inf)
        for joint, value in self.acceleration_limits:
            if joint not in names:
                raise RobotModelError(
                    f"{self.where}: 'acceleration_limits' names '{joint}', not a joint of the chain {names}"
                )
            out[names.index(joint)] = value
        return out

    @property
    def home_q(self) -> np.ndarray:
        """Home pose in chain order (zeros projected into the limits when the card gives none)."""
        model = self.model
        if self.home is None:
            return model.clip(np.zeros(model.dof))
        home = np.array(self.home, dtype=float)
        if home.shape != (model.dof,):
            raise RobotModelError(
                f"{self.where}: 'home' has {home.size} values, the chain has {model.dof} joints {list(model.joint_names)}"
            )
        if model.limit_violations(home).any():
            bad = [n for n, v in zip(model.joint_names, model.limit_violations(home), strict=True) if v]
            raise RobotModelError(f"{self.where}: 'home' pose is outside the limits of {bad}")
        return home


# ----------------------------------------------------------------------------- the card schema
def _string(value: object, where: str) -> str:
    if not isinstance(value, str):
        raise RobotModelError(f"{where} must be a string, not {kind_of(value)}")
    return value


def _nonempty(value: object, where: str) -> str:
    text = _string(value, where)
    if not text.strip():
        raise RobotModelError(f"{where} must be a non-empty string")
    return text


def _card_name(value: object, where: str) -> str:
    text = _string(value, where)
    problem = name_problem(text)
    if problem:
        raise RobotModelError(f"{where} {problem}")
    return text


def _kind(value: object, where: str) -> str:
    text = _string(value, where)
    if text not in CARD_KINDS:
        raise RobotModelError(f"{where} must be one of {', '.join(CARD_KINDS)}, not {kind_of(value)}")
    return text


def _angles(value: object, where: str) -> tuple[float, ...]:
    need = "a list of finite numbers (rad, one per chain joint)"
    if not isinstance(value, list) or not value:
        raise RobotModelError(f"{where} must be {need}, not {kind_of(value)}")
    for index, item in enumerate(value):
        if number_problem(item) is not None:
            raise RobotModelError(f"{where} must be {need}; item {index} is {kind_of(item)}")
    return tuple(float(v) for v in value)


def _matrix(value: object, where: str) -> tuple[tuple[int, ...], ...]:
    need = "a list of rows of three integers 0-3 (roll, pitch, yaw)"
    if (
        not isinstance(value, list)
        or not value
        or not all(isinstance(row, list) and len(row) == 3 for row in value)
    ):
        raise RobotModelError(f"{where} must be {need}, not {kind_of(value)}")
    for row in value:
        for item in row:
            if number_problem(item, Bound(minimum=0, maximum=3), integer=True) is not None:
                raise RobotModelError(f"{where} must be {need}; row {row} holds {kind_of(item)}")
    rows = tuple(tuple(int(v) for v in row) for row in value)
    try:
        JointMatrix(np.array(rows))
    except JointMatrixError as err:
        raise RobotModelError(f"{where}: {err}") from None
    return rows


def _direction(value: object, where: str) -> tuple[float, float, float]:
    need = "three finite numbers, not all zero"
    if not isinstance(value, list) or len(value) != 3 or any(number_problem(v) for v in value):
        raise RobotModelError(f"{where} must be {need}, not {kind_of(value)}")
    vector = tuple(float(v) for v in value)
    if not any(vector):
        raise RobotModelError(f"{where} must be {need}")
    return vector  # type: ignore[return-value]


_HUMAN_ARM_KEYS: dict[str, tuple[Bound, bool]] = {
    "upper_arm": (POSITIVE, False),
    "forearm": (POSITIVE, False),
    "hand": (POSITIVE, False),
    "dof": (Bound(minimum=5, maximum=7), True),
}


def _human_arm(value: object, where: str) -> HumanArmSpec:
    if not isinstance(value, dict):
        raise RobotModelError(
            f"{where} must be a table of upper_arm, forearm, hand (m) and dof, not {kind_of(value)}"
        )
    for key, item in value.items():
        if key not in _HUMAN_ARM_KEYS:
            raise RobotModelError(f"{where}: {unknown_key_reason(key, _HUMAN_ARM_KEYS)}")
        bound, integer = _HUMAN_ARM_KEYS[key]
        problem = number_problem(item, bound, integer=integer)
        if problem is None and key == "dof" and item not in (5, 7):
            problem = "must be 5 or 7"
        if problem is not None:
            raise RobotModelError(f"{where}.{key} {problem}")
    return HumanArmSpec(**value)


def _height(value: object, where: str) -> float:
    problem = number_problem(value)
    if problem is not None:
        raise RobotModelError(f"{where} (m, the floor's height in the base frame) {problem}")
    return float(value)  # type: ignore[arg-type]


def _joint_rates(value: object, where: str) -> tuple[tuple[str, float], ...]:
    if not isinstance(value, dict) or not value:
        raise RobotModelError(f"{where} must be a table of joint = limit (rad/s^2), not {kind_of(value)}")
    for joint, item in value.items():
        problem = number_problem(item, POSITIVE)
        if problem is not None:
            raise RobotModelError(f"{where}.{joint} (rad/s^2) {problem}")
    return tuple((str(joint), float(item)) for joint, item in value.items())


CARD_KINDS = ("robot", "human")
# key -> (reader, required); every other key of a card is an error.
CARD_SCHEMA: dict[str, tuple[Callable[[object, str], object], bool]] = {
    "name": (_card_name, True),
    "urdf": (_nonempty, True),
    "base_link": (_nonempty, True),
    "tip_link": (_nonempty, True),
    "title": (_string, False),
    "kind": (_kind, False),
    "home": (_angles, False),
    "joint_matrix": (_matrix, False),
    "paper_joint_matrix": (_matrix, False),
    "source": (_string, False),
    "forward": (_direction, False),
    "floor": (_height, False),
    "acceleration_limits": (_joint_rates, False),
    "human_arm": (_human_arm, False),
    "lerobot": (read_lerobot_table, False),
}


def _read_toml(path: Path) -> dict:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise RobotModelError(f"{path}: robot card not found") from None
    except OSError as err:
        raise RobotModelError(f"{path}: cannot read the robot card ({err.strerror or err})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise RobotModelError(
            f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start})"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise RobotModelError(f"{path}: not valid TOML: {err}") from None


def _resolve_urdf(text: str, card_path: Path) -> Path:
    if text.startswith(EXAMPLE_ROBOT_DATA):
        inside = text[len(EXAMPLE_ROBOT_DATA) :]
        try:
            share = example_robot_data_dir().parent
        except FileNotFoundError as err:
            raise RobotModelError(f"{card_path}: 'urdf' {text}: {err}") from None
        path = share / inside
        if Path(inside).is_absolute() or ".." in Path(inside).parts or not path.is_file():
            raise RobotModelError(f"{card_path}: 'urdf' {text}: no such file in {share}")
        return path
    urdf = Path(text)
    if not urdf.is_absolute():
        for folder in (robots_dir(), card_path.parent):
            if (folder / urdf).is_file():
                return folder / urdf
    return urdf


def read_card(path: str | Path) -> RobotCard:
    """Read one robot card file, checking every key's type and range against :data:`CARD_SCHEMA`."""
    path = Path(path)
    data = _read_toml(path)
    for key in data:
        if key not in CARD_SCHEMA:
            raise RobotModelError(f"{path}: {unknown_key_reason(key, CARD_SCHEMA)}")
    missing = [key for key, (_, required) in CARD_SCHEMA.items() if required and key not in data]
    if missing:
        raise RobotModelError(f"{path}: robot card lacks {', '.join(missing)}")
    values = {key: CARD_SCHEMA[key][0](value, f"{path}: '{key}'") for key, value in data.items()}
    spec = values.get("human_arm")
    if spec is not None and (values["base_link"], values["tip_link"]) != ("torso", spec.tip_link):
        raise RobotModelError(
            f"{path}: a {spec.dof}-DoF human_arm runs from 'torso' to '{spec.tip_link}', "
            f"not '{values['base_link']}' to '{values['tip_link']}'"
        )
    urdf = _resolve_urdf(values["urdf"], path)
    if not urdf.is_file() and spec is None:
        raise RobotModelError(
            f"{path}: URDF '{values['urdf']}' not found in {robots_dir()} nor beside the card"
        )
    return RobotCard(
        name=values["name"],
        urdf=urdf,
        base_link=values["base_link"],
        tip_link=values["tip_link"],
        title=values.get("title", ""),
        kind=values.get("kind", "robot"),
        home=values.get("home"),
        joint_matrix=values.get("joint_matrix"),
        paper_joint_matrix=values.get("paper_joint_matrix"),
        source=values.get("source", ""),
        forward=values.get("forward"),
        floor=values.get("floor"),
        acceleration_limits=values.get("acceleration_limits"),
        lerobot=values.get("lerobot"),
        card_path=path,
        human_spec=spec,
    )


def list_cards(kind: str | None = None) -> list[RobotCard]:
    """Every bundled card (optionally only robots or only humans), sorted by name."""
    cards = []
    for path in sorted(robot_cards_dir().glob("*.toml")):
        try:
            card = read_card(path)
        except RobotModelError as err:
            warnings.warn(f"skipping robot card: {err}", stacklevel=2)
            continue
        if kind is None or card.kind == kind:
            cards.append(card)
    return cards


def load_card(name_or_path: str | Path) -> RobotCard:
    """A bundled card by name ('nao', 'human', ...) or a card file by path, with its chain, home pose
    and joint matrix checked so that a bad card fails before any work."""
    text = str(name_or_path)
    if text.endswith(".toml") or Path(text).is_file():
        return read_card(text).checked()
    name = HUMAN_CARD_ALIASES.get(text, text)
    path = robot_cards_dir() / f"{name}.toml"
    if name_problem(name) is not None or not path.is_file():
        known = sorted(p.stem for p in robot_cards_dir().glob("*.toml"))
        hint = closest_hint(text, known)
        raise RobotModelError(
            f"unknown robot '{text}'{f' ({hint[2:]})' if hint else ''}; robot cards are: {', '.join(known)} "
            f"(or pass a .toml card path)"
        )
    return read_card(path).checked()
