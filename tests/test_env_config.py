"""The ``xekbc_pybullet`` env config: everything it knows comes from its fields, never from the
running command line."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import draccus
import pytest
import torch
from lerobot.envs.configs import EnvConfig
from safetensors.torch import save_file

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.sim.checkpoint import RobotMismatchError


@pytest.fixture(scope="module")
def nao_dataset(tmp_path_factory) -> Path:  # noqa: ANN001
    root = tmp_path_factory.mktemp("env_config")
    options = BuildOptions(progress=False, segments=((0.0, 1.0),))
    return build_datasets([bundled_demo()], ["nao"], root, options).datasets["nao"]


@dataclass
class EvalLike:
    env: EnvConfig


def _checkpoint(folder: Path, dataset: Path, environment_state: bool) -> Path:
    """A checkpoint folder as LeRobot saves one: config, weights, training config naming the dataset."""
    folder.mkdir(parents=True)
    dof = load_card("nao").model.dof
    inputs = {"observation.state": {"type": "STATE", "shape": [dof]}}
    if environment_state:
        inputs["observation.environment_state"] = {"type": "ENV", "shape": [dof]}
    config = {
        "type": "act",
        "input_features": inputs,
        "output_features": {"action": {"type": "ACTION", "shape": [dof]}},
    }
    (folder / "config.json").write_text(json.dumps(config))
    save_file({"weight": torch.zeros(dof)}, str(folder / "model.safetensors"))
    (folder / "train_config.json").write_text(json.dumps({"dataset": {"root": str(dataset)}}))
    return folder


def test_the_command_line_is_not_read(monkeypatch, tmp_path: Path, nao_dataset: Path) -> None:  # noqa: ANN001
    checkpoint = _checkpoint(tmp_path / "ckpt", nao_dataset, environment_state=True)
    monkeypatch.setattr(
        sys, "argv", ["lerobot-eval", f"--policy.path={checkpoint}", "--env.type=xekbc_pybullet"]
    )
    config = XekbcPyBulletEnvConfig(robot="amir")
    assert config.policy_path is None and not config.environment_state
    assert "environment_state" not in config.features
    config.check_policy()  # no checkpoint named: nothing to check, even with a NAO checkpoint on the command line
    with pytest.raises(XekbcError, match="--env.dataset_root=ROOT .* or --env.policy_path=CKPT"):
        config.resolved_dataset_root()


def test_an_explicit_checkpoint_sets_the_reference_the_inputs_and_the_robot_check(
    tmp_path: Path, nao_dataset: Path
) -> None:
    checkpoint = _checkpoint(tmp_path / "ckpt", nao_dataset, environment_state=True)
    args = ["--env.type=xekbc_pybullet", "--env.robot=nao", f"--env.policy_path={checkpoint}"]
    config = draccus.parse(EvalLike, args=args).env  # as lerobot-eval parses its --env.* options
    assert isinstance(config, XekbcPyBulletEnvConfig) and config.policy_path == str(checkpoint)
    assert config.environment_state and config.features["environment_state"].shape == (5,)
    assert config.resolved_dataset_root() == nao_dataset
    assert config.gym_kwargs["dataset_root"] == str(nao_dataset)
    config.check_policy()

    plain = _checkpoint(tmp_path / "plain", nao_dataset, environment_state=False)
    given = XekbcPyBulletEnvConfig(robot="nao", policy_path=str(plain), dataset_root="/elsewhere")
    assert not given.environment_state and given.resolved_dataset_root() == Path("/elsewhere")

    other = XekbcPyBulletEnvConfig(robot="amir", policy_path=str(checkpoint))
    with pytest.raises(RobotMismatchError, match="trained for robot 'nao'.*cannot drive robot 'amir'"):
        other.check_policy()


def test_a_policy_path_that_is_not_a_checkpoint_is_refused_by_name(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere"
    with pytest.raises(XekbcError, match=f"--env.policy_path {missing}: not a checkpoint folder"):
        XekbcPyBulletEnvConfig(robot="nao", policy_path=str(missing))
