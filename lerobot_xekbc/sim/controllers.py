"""What drives a simulated rollout: the ``Controller`` protocol and its three kinds (a LeRobot
checkpoint, a policy object trained in this process, the episode's own actions replayed).

Controllers speak the dataset's units, as the policies trained on it do: the state they get and the
target they return are ``observation.state`` / ``action`` values (rad for URDF angles; an SO-101
dataset's degrees and gripper). The rollout converts to and from the simulated joints
(``sim.boundary``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Protocol

import numpy as np

from lerobot_xekbc.datasets import ENVIRONMENT_STATE, STATE
from lerobot_xekbc.datasets.reader import EMBODIMENT, MergedRobot
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.kinematics.lerobot_units import card_units
from lerobot_xekbc.sim.checkpoint import CheckpointInfo, check_policy_robot, read_checkpoint
from lerobot_xekbc.sim.reference import Reference


class Controller(Protocol):
    """Maps the step index and the simulated state to the next target, both in the dataset's units."""

    name: str

    def check_robot(self, card: RobotCard) -> None:
        """Refuse to drive ``card``'s robot if the controller was made for another."""

    def reset(self) -> None:
        """Forget everything from a previous rollout."""

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        """The target (``action``) for control step ``step`` from the state ``q`` (``observation.state``)."""


class PolicyController:
    """A checkpoint loaded with LeRobot's own code; maps the simulated joint state to the next target.

    Every rollout starts from torch's generator seeded with ``seed``, so that a sampling policy (the
    energy search, a diffusion policy's noise) gives the same rollout from the same checkpoint.
    A policy trained on a cross-embodiment dataset drives any of its robots: the robot's joints go
    into the shared vector (with its ``observation.embodiment`` where the policy takes it) and its
    own entries of the shared action come back."""

    def __init__(self, path: str | Path, device: str = "cpu", task: str = "", seed: int = 0) -> None:
        logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors
        from lerobot.utils.import_utils import register_third_party_plugins

        register_third_party_plugins()
        self.info: CheckpointInfo = read_checkpoint(path)
        path = self.info.path
        config = PreTrainedConfig.from_pretrained(path)
        config.device = device
        self.policy = get_policy_class(config.type).from_pretrained(path, config=config)
        self.policy.eval()
        self.pre, self.post = make_pre_post_processors(
            self.policy.config,
            pretrained_path=str(path),
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        inputs = self.policy.config.input_features or {}
        self.environment_state = ENVIRONMENT_STATE in inputs
        self.embodiment = EMBODIMENT in inputs
        self.place: MergedRobot | None = None  # the driven robot's entries of a cross-embodiment policy
        self.units = None
        self.task = task
        self.seed = seed
        self.name = str(path)
        self._torch = torch

    def check_robot(self, card: RobotCard) -> None:
        """Refuse to drive a robot other than the one the checkpoint was trained for."""
        check_policy_robot(self.info, card.name, tuple(card.model.joint_names), card_units(card).size)
        if self.info.robots:
            self.place, self.units = self.info.robots[card.name], card_units(card)

    def reset(self) -> None:
        """Clear the policy's observation window and action queue, and reseed torch's generator."""
        self._torch.manual_seed(self.seed)
        self.policy.reset()

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        torch = self._torch
        place = self.place
        if self.info.robots and place is None:
            raise RuntimeError("a cross-embodiment policy drives a robot once check_robot has named it")
        values = np.asarray(q, dtype=float) if place is None else place.shared(self.units.to_chain(q))
        state = torch.as_tensor(np.asarray(values, dtype=np.float32)).unsqueeze(0)
        observation = {STATE: state, "task": [self.task]}
        if self.environment_state:
            observation[ENVIRONMENT_STATE] = state.clone()
        if self.embodiment and place is not None:
            observation[EMBODIMENT] = torch.as_tensor(place.embodiment).unsqueeze(0)
        with torch.inference_mode():
            action = self.post(self.policy.select_action(self.pre(observation)))
        target = action.detach().to("cpu").numpy().reshape(-1).astype(float)
        return target if place is None else self.units.from_chain(place.joints(target))


class InProcessController:
    """A policy object trained in this process whose ``select_action`` takes the raw state in the
    dataset's units (``xekbc_ibc`` wrapped with its processors in ``PolicyWithProcessors``): for
    benchmarks that skip the checkpoint."""

    def __init__(self, policy, name: str = "in-process policy") -> None:  # noqa: ANN001
        import torch

        self.policy = policy
        self.name = name
        self._torch = torch

    def check_robot(self, card: RobotCard) -> None:
        """Nothing to check: the caller built the policy for this robot's dataset."""

    def reset(self) -> None:
        """Clear the policy's observation window."""
        self.policy.reset()

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        state = self._torch.as_tensor(np.asarray(q, dtype=np.float32)).unsqueeze(0)
        with self._torch.inference_mode():
            return self.policy.select_action({STATE: state}).reshape(-1).numpy().astype(float)


class ReplayController:
    """The episode's own actions, open loop: checks the simulator, not a policy."""

    name = "replay"

    def __init__(self, reference: Reference) -> None:
        self.actions = reference.observed_actions

    def check_robot(self, card: RobotCard) -> None:
        """Nothing to check: the episode's actions are its own robot's (the caller matches the joints)."""

    def reset(self) -> None:
        """Nothing to clear."""

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        """The episode's action at ``step``; past the episode's end, its last (the arm holds still)."""
        return self.actions[min(step, len(self.actions) - 1)]
