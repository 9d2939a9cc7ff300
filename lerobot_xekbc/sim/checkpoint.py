"""What a policy checkpoint was trained on, and the refusal to run it on another robot."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from lerobot_xekbc.datasets import ENVIRONMENT_STATE, STATE, is_dataset, read_info
from lerobot_xekbc.datasets.reader import EMBODIMENT, MergedRobot, merged_robots
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits
from lerobot_xekbc.policy.migration import PAIRS
from lerobot_xekbc.policy.normalisation import units_of

WEIGHTS_FILE = "model.safetensors"


class RobotMismatchError(XekbcError, ValueError):
    """A policy is asked to drive a robot it was not trained for."""


class RateMismatchError(XekbcError, ValueError):
    """A policy is asked to run at another control rate than the frame rate it was trained at."""


class CheckpointError(XekbcError, ValueError):
    """A checkpoint folder lacks its weights or holds a damaged weights file."""


@dataclass(frozen=True)
class CheckpointInfo:
    """A checkpoint folder's policy type, input features and training dataset: ``joint_names`` are
    the chain joints the dataset drives, ``units`` its units (None when the dataset is not found)."""

    path: Path
    policy_type: str
    state_dim: int | None
    uses_environment_state: bool
    dataset_root: Path | None
    robot: str | None
    joint_names: tuple[str, ...]
    units: DatasetUnits | None = None
    robots: dict[str, MergedRobot] | None = None  # a cross-embodiment dataset's robots
    uses_embodiment: bool = False  # takes observation.embodiment
    fps: float | None = None  # its training dataset's frame rate: the policy steps once per frame

    def describe(self) -> str:
        """'robot <name> (joints [...])' as far as the checkpoint tells."""
        if self.robots:
            return f"the robots {', '.join(self.robots)} (a cross-embodiment dataset)"
        name = self.robot or "unknown"
        joints = list(self.joint_names) if self.joint_names else f"{self.state_dim} unnamed"
        return f"robot '{name}' (joints {joints})"


def _read_json(path: Path, what: str) -> dict:
    """A JSON file of the checkpoint, or an error naming the file."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CheckpointError(f"{path}: {what} not found") from None
    except json.JSONDecodeError as err:
        raise CheckpointError(f"{path}: not valid JSON ({err})") from None


def _resolve_root(root: str, checkpoint: Path) -> Path | None:
    """The training dataset folder: as written, else relative to the checkpoint's ancestors."""
    candidate = Path(root).expanduser()
    if candidate.is_absolute():
        return candidate if candidate.is_dir() else None
    if candidate.is_dir():
        return candidate.resolve()
    for parent in checkpoint.resolve().parents:
        if is_dataset(parent / candidate):
            return parent / candidate
    return None


def check_weights(folder: Path) -> Path:
    """``folder/model.safetensors`` if it is a whole safetensors file: its header must parse and the
    tensors it lists must end exactly at the end of the file (a truncated copy is refused by name)."""
    file = folder / WEIGHTS_FILE
    if not file.is_file():
        raise CheckpointError(f"{file}: not found; a policy checkpoint keeps its weights in {WEIGHTS_FILE}")
    size = file.stat().st_size
    with file.open("rb") as stream:
        head = stream.read(8)
        length = int.from_bytes(head, "little") if len(head) == 8 else -1
        if not 0 < length <= size - 8:
            raise CheckpointError(
                f"{file}: truncated or not a safetensors file ({size} bytes, no complete header)"
            )
        try:
            header = json.loads(stream.read(length))
            end = max(
                (int(t["data_offsets"][1]) for k, t in header.items() if k != "__metadata__"), default=0
            )
        except (ValueError, TypeError, KeyError, IndexError, AttributeError):
            raise CheckpointError(f"{file}: not a safetensors file (its header does not parse)") from None
    if 8 + length + end != size:
        raise CheckpointError(
            f"{file}: truncated or damaged ({size} bytes; its header describes {8 + length + end})"
        )
    return file


def read_checkpoint(path: str | Path) -> CheckpointInfo:
    """Read config.json and train_config.json of a ``pretrained_model`` folder and check its weights file."""
    path = Path(path)
    if (
        path.is_dir()
        and not (path / "config.json").is_file()
        and (path / "pretrained_model" / "config.json").is_file()
    ):
        path = path / "pretrained_model"
    config = _read_json(path / "config.json", "policy config")
    old_fields = sorted(k for pair in PAIRS.values() for k in pair if k in config)
    if config.get("type") == "xekbc_ibc" and old_fields:
        raise XekbcError(
            f"{path}: an xekbc_ibc checkpoint of the older format (fields {', '.join(old_fields)}); "
            f"convert it with: python -m lerobot_xekbc.policy.migration {path} NEW_FOLDER"
        )
    check_weights(path)
    inputs = config.get("input_features") or {}
    state = inputs.get(STATE, {}).get("shape")
    root = None
    train_path = path / "train_config.json"
    if train_path.is_file():
        dataset = _read_json(train_path, "training config").get("dataset") or {}
        if dataset.get("root"):
            root = _resolve_root(str(dataset["root"]), path)
    dataset = read_info(root) if root is not None else None
    robots = merged_robots(dataset) if dataset is not None and dataset.cross_embodiment else None
    units = units_of(dataset) if dataset is not None and robots is None else None
    return CheckpointInfo(
        path=path,
        policy_type=str(config.get("type", "?")),
        state_dim=int(state[0]) if state else None,
        uses_environment_state=ENVIRONMENT_STATE in inputs,
        dataset_root=root,
        robot=dataset.robot if dataset is not None else None,
        joint_names=units.joint_names if units is not None else (),
        units=units,
        robots=robots,
        uses_embodiment=EMBODIMENT in inputs,
        fps=dataset.fps if dataset is not None else None,
    )


def check_policy_robot(
    info: CheckpointInfo, robot: str, joint_names: tuple[str, ...], state_dim: int | None = None
) -> None:
    """Refuse a checkpoint whose training robot or joints differ from the simulated robot's;
    ``state_dim`` is the robot's state size in its datasets' units (default: one per joint), checked
    when the checkpoint's dataset is not found."""
    target = f"robot '{robot}' (joints {list(joint_names)})"
    if info.robots:
        known = info.robots.get(robot)
        if known is None or tuple(known.joint_names) != tuple(joint_names):
            raise RobotMismatchError(
                f"{info.path}: this {info.policy_type} policy was trained on {info.describe()}, "
                f"it cannot drive {target}; evaluate it on one of them"
            )
        return
    same_joints = (
        tuple(info.joint_names) == tuple(joint_names)
        if info.joint_names
        else info.state_dim in (None, len(joint_names) if state_dim is None else state_dim)
    )
    same_robot = info.robot is None or info.robot == robot
    if not (same_joints and same_robot):
        raise RobotMismatchError(
            f"{info.path}: this {info.policy_type} policy was trained for {info.describe()}, "
            f"it cannot drive {target}; evaluate it on its own robot or train one for '{robot}'"
        )


def check_policy_rate(info: CheckpointInfo, fps: float, where: str) -> None:
    """Refuse to run a policy at ``fps`` when its training dataset had another frame rate: it steps
    once per frame, so at twice the rate it would move twice as fast, past the speed limits the
    training data kept. Unchecked when the checkpoint's dataset is not found."""
    if info.fps is None or abs(info.fps - fps) <= 1e-6 * info.fps:
        return
    raise RateMismatchError(
        f"{where} runs at {fps:g} fps, the policy {info.path} was trained at {info.fps:g} fps "
        f"({info.dataset_root}); it takes one step per training frame and would move {fps / info.fps:.2g}x "
        f"as fast. Build the reference at the policy's rate (xekbc build-dataset --target-fps {info.fps:g}) "
        "or train the policy at this one"
    )
