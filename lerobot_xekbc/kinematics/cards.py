"""Robot cards: one TOML file per embodiment naming its URDF, chain, home pose and optional K.

Cards live in ``configs/robots/<name>.toml``. A card's ``urdf`` is resolved against the bundled
``robots/`` folder first, then against the card's own folder, so users can keep cards beside their
own robot descriptions.
"""

from __future__ import annotations

import tomllib
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import RobotModelError
from lerobot_xekbc.kinematics.derive import derive_joint_matrix, explicit_joint_matrix
from lerobot_xekbc.kinematics.human_arm import HumanArmSpec, human_arm_model
from lerobot_xekbc.kinematics.joint_matrix import JointMatrix
from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.resources import robot_cards_dir, robots_dir

HUMAN_CARD_ALIASES = {"human": "human_5dof"}
_REQUIRED_KEYS = ("name", "urdf", "base_link", "tip_link")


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
    card_path: Path | None = None
    human_spec: HumanArmSpec | None = field(default=None, compare=False)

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
            return explicit_joint_matrix(self.model, np.array(self.joint_matrix))
        return derive_joint_matrix(self.model)

    @property
    def home_q(self) -> np.ndarray:
        """Home pose in chain order (zeros projected into the limits when the card gives none)."""
        model = self.model
        if self.home is None:
            return model.clip(np.zeros(model.dof))
        home = np.array(self.home, dtype=float)
        if home.shape != (model.dof,):
            raise RobotModelError(
                f"{self.card_path}: home has {home.size} values, the chain has {model.dof} joints {list(model.joint_names)}"
            )
        if model.limit_violations(home).any():
            bad = [n for n, v in zip(model.joint_names, model.limit_violations(home)) if v]
            raise RobotModelError(f"{self.card_path}: home pose is outside the limits of {bad}")
        return home


def _matrix(value: object, key: str, path: Path) -> tuple[tuple[int, ...], ...] | None:
    if value is None:
        return None
    try:
        rows = tuple(tuple(int(v) for v in row) for row in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise RobotModelError(f"{path}: '{key}' must be a list of rows of three integers") from None
    if not rows or any(len(row) != 3 for row in rows):
        raise RobotModelError(f"{path}: '{key}' must be a list of rows of three integers, got {value}")
    return rows


def _vector(value: object, key: str, path: Path) -> tuple[float, float, float] | None:
    if value is None:
        return None
    try:
        vector = tuple(float(v) for v in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise RobotModelError(f"{path}: '{key}' must be three numbers") from None
    if len(vector) != 3 or not any(vector):
        raise RobotModelError(f"{path}: '{key}' must be three numbers, not all zero; got {value}")
    return vector  # type: ignore[return-value]


def read_card(path: str | Path) -> RobotCard:
    """Read one robot card file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RobotModelError(f"{path}: robot card not found") from None
    except tomllib.TOMLDecodeError as err:
        raise RobotModelError(f"{path}: not valid TOML ({err})") from None
    missing = [key for key in _REQUIRED_KEYS if key not in data]
    if missing:
        raise RobotModelError(f"{path}: robot card lacks {', '.join(missing)}")
    urdf = Path(data["urdf"])
    if not urdf.is_absolute():
        for folder in (robots_dir(), path.parent):
            if (folder / urdf).is_file():
                urdf = folder / urdf
                break
    human = data.get("human_arm")
    spec = HumanArmSpec(**human) if isinstance(human, dict) else None
    if not urdf.is_file() and spec is None:
        raise RobotModelError(f"{path}: URDF '{data['urdf']}' not found in {robots_dir()} nor beside the card")
    home = data.get("home")
    return RobotCard(
        name=str(data["name"]),
        urdf=urdf,
        base_link=str(data["base_link"]),
        tip_link=str(data["tip_link"]),
        title=str(data.get("title", "")),
        kind=str(data.get("kind", "robot")),
        home=tuple(float(v) for v in home) if home is not None else None,
        joint_matrix=_matrix(data.get("joint_matrix"), "joint_matrix", path),
        paper_joint_matrix=_matrix(data.get("paper_joint_matrix"), "paper_joint_matrix", path),
        source=str(data.get("source", "")),
        forward=_vector(data.get("forward"), "forward", path),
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
    """A bundled card by name ('nao', 'human', ...) or a card file by path."""
    text = str(name_or_path)
    if text.endswith(".toml") or Path(text).is_file():
        return read_card(text)
    name = HUMAN_CARD_ALIASES.get(text, text)
    path = robot_cards_dir() / f"{name}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in robot_cards_dir().glob("*.toml"))
        raise RobotModelError(f"unknown robot '{text}'; robot cards are: {', '.join(known)} (or pass a .toml card path)")
    return read_card(path)
