"""Closed-loop rollouts of a LeRobot policy checkpoint in the simulator, and open-loop replays."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_builders.reading import STATE
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.sim.checkpoint import CheckpointInfo, check_policy_robot, read_checkpoint
from lerobot_xekbc.sim.reference import ENVIRONMENT_STATE, Reference
from lerobot_xekbc.sim.simulation import ArmSimulation

PROGRESS_MIN_STEPS = 90

Controller = Callable[[int, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Rollout:
    """What the simulated robot did: T + 1 joint states (frame 0 = the episode's first) and T targets."""

    q: np.ndarray
    targets: np.ndarray
    positions: np.ndarray
    peak_speed: np.ndarray
    fps: float
    controller: str

    @property
    def steps(self) -> int:
        """Control steps taken."""
        return len(self.targets)


class PolicyController:
    """A checkpoint loaded with LeRobot's own code; maps the simulated joint state to the next target."""

    def __init__(self, path: str | Path, device: str = "cpu", task: str = "") -> None:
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
        self.environment_state = ENVIRONMENT_STATE in (self.policy.config.input_features or {})
        self.task = task
        self.name = str(path)
        self._torch = torch

    def check_robot(self, card: RobotCard) -> None:
        """Refuse to drive a robot other than the one the checkpoint was trained for."""
        check_policy_robot(self.info, card.name, tuple(card.model.joint_names))

    def reset(self) -> None:
        """Clear the policy's observation window and action queue."""
        self.policy.reset()

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        torch = self._torch
        state = torch.as_tensor(np.asarray(q, dtype=np.float32)).unsqueeze(0)
        observation = {STATE: state, "task": [self.task]}
        if self.environment_state:
            observation[ENVIRONMENT_STATE] = state.clone()
        with torch.inference_mode():
            action = self.post(self.policy.select_action(self.pre(observation)))
        return action.detach().to("cpu").numpy().reshape(-1).astype(float)


class InProcessController:
    """A policy object trained in this process whose ``select_action`` takes the raw joint state
    (``xekbc_ibc`` normalises with its own statistics): for benchmarks that skip the checkpoint."""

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
        self.actions = reference.actions

    def reset(self) -> None:
        """Nothing to clear."""

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        return self.actions[step]


def run_rollout(
    sim: ArmSimulation,
    reference: Reference,
    controller: PolicyController | InProcessController | ReplayController,
    progress: bool = True,
) -> Rollout:
    """Start at the episode's first state and send the controller's targets for the episode's length."""
    from tqdm import tqdm

    q = sim.reset(reference.states[0])
    controller.reset()
    states, targets = [q], []
    steps = range(reference.steps)
    bar = tqdm(
        steps,
        desc=f"{sim.card.name} rollout",
        unit="step",
        leave=False,
        disable=not progress or reference.steps < PROGRESS_MIN_STEPS,
    )
    for step in bar:
        target = np.asarray(controller(step, q), dtype=float).reshape(-1)
        targets.append(sim.model.clip(target))
        q = sim.step(target)
        states.append(q)
    states_array = np.array(states)
    positions = np.array([sim.model.fk(s).position for s in states_array])
    return Rollout(
        q=states_array,
        targets=np.array(targets),
        positions=positions,
        peak_speed=sim.peak_speed.copy(),
        fps=sim.params.fps,
        controller=controller.name,
    )
