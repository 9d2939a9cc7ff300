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
from lerobot_xekbc.datasets.placement import PlacedRobot
from lerobot_xekbc.datasets.reader import EMBODIMENT, MergedRobot
from lerobot_xekbc.errors import XekbcError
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
    own entries of the shared action come back. Given ``unseen_dataset``, it drives a robot outside
    the set zero-shot: placed in the layout, its joints without an entry held where they started.

    The rollout guards the targets itself (``run_rollout``: the card's guard with the evaluation's
    margin, or none), so the checkpoint's post-processor guard (``xekbc_collision_guard``) is turned off
    unless ``policy_guard``: the targets the rollout reports as commanded are then the policy's own.
    Kept on, it passes the rollout's guard targets that guard sends unchanged (the same card and margin)."""

    def __init__(
        self,
        path: str | Path,
        device: str = "cpu",
        task: str = "",
        seed: int = 0,
        unseen_dataset: Path | None = None,
        policy_guard: bool = False,
    ) -> None:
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
        from lerobot_xekbc.policy.collision_guard_step import CollisionGuardStep

        for step in self.post.steps:
            if isinstance(step, CollisionGuardStep):
                step.active = policy_guard
        inputs = self.policy.config.input_features or {}
        self.environment_state = ENVIRONMENT_STATE in inputs
        self.embodiment = EMBODIMENT in inputs
        # The driven robot's entries of a cross-embodiment policy's shared vector.
        self.place: MergedRobot | PlacedRobot | None = None
        self.unseen_dataset = unseen_dataset  # a robot outside the set: its own dataset, for its statistics
        self._hold: np.ndarray | None = None  # a placed robot's chain angles at the rollout's start
        self.units = None
        self.task = task
        self.seed = seed
        self.name = str(path)
        self._torch = torch

    def check_robot(self, card: RobotCard) -> None:
        """Refuse to drive a robot other than the one the checkpoint was trained for (or, with
        ``unseen_dataset``, place a robot outside a cross-embodiment policy's set in its layout)."""
        if self.unseen_dataset is not None:
            self._place_unseen(card)
            return
        check_policy_robot(self.info, card.name, tuple(card.model.joint_names), card_units(card).size)
        if self.info.robots:
            self.place, self.units = self.info.robots[card.name], card_units(card)

    def _place_unseen(self, card: RobotCard) -> None:
        """Zero-shot: the robot's joints in the policy's shared layout (``datasets.placement``), and
        for per-robot statistics a row of its own, fitted from its dataset."""
        from lerobot_xekbc.datasets import read_info
        from lerobot_xekbc.datasets.placement import place_robot
        from lerobot_xekbc.policy.normalisation import fit_placed_robot
        from lerobot_xekbc.policy.processor_steps import statistics_steps
        from lerobot_xekbc.policy.processor_xekbc_ibc import noise_at_rate

        robots = self.info.robots
        if not robots:
            raise XekbcError(
                f"{self.info.path}: a zero-shot rollout needs a policy trained on a cross-embodiment dataset, "
                f"this one was trained on {self.info.describe()}"
            )
        if card.name in robots:
            raise XekbcError(
                f"{self.info.path}: robot '{card.name}' is one of the policy's robots ({', '.join(robots)}); "
                "a zero-shot rollout is for a robot outside its set"
            )
        root = self.info.dataset_root
        self.place = place_robot(read_info(root).cross_embodiment, card, str(root))
        self.units = card_units(card)
        steps = statistics_steps(self.pre, self.post)
        if steps and steps[0].statistics is not None and steps[0].statistics.robots == len(robots):
            config = self.policy.config
            unseen = read_info(self.unseen_dataset)
            row = fit_placed_robot(unseen, self.place, noise_at_rate(config, unseen), config.bound_margin)
            for step in steps:
                step.load_state_dict(step.statistics.with_row(row).state_dict())

    def reset(self) -> None:
        """Clear the policy's observation window and action queue, and reseed torch's generator."""
        self._torch.manual_seed(self.seed)
        self.policy.reset()
        self._hold = None

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        torch = self._torch
        place = self.place
        if self.info.robots and place is None:
            raise RuntimeError("a cross-embodiment policy drives a robot once check_robot has named it")
        chain = None if place is None else self.units.to_chain(q)
        if isinstance(place, PlacedRobot) and self._hold is None:
            self._hold = chain
        values = np.asarray(q, dtype=float) if place is None else place.shared(chain)
        state = torch.as_tensor(np.asarray(values, dtype=np.float32)).unsqueeze(0)
        observation = {STATE: state, "task": [self.task]}
        if self.environment_state:
            observation[ENVIRONMENT_STATE] = state.clone()
        if self.embodiment and place is not None:
            observation[EMBODIMENT] = torch.as_tensor(place.embodiment).unsqueeze(0)
        with torch.inference_mode():
            action = self.post(self.policy.select_action(self.pre(observation)))
        target = action.detach().to("cpu").numpy().reshape(-1).astype(float)
        if place is None:
            return target
        own = place.joints(target, self._hold) if isinstance(place, PlacedRobot) else place.joints(target)
        return self.units.from_chain(own)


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
