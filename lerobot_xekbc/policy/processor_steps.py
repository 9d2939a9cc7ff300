"""The processor steps of ``xekbc_ibc``: the observation window, the training state noise, the joint
normaliser, and the absolute joint target clipped to the joint limits (the collision guard of that
target is ``collision_guard_step``). Registered with LeRobot, so checkpoints' processor files name them and
``make_pre_post_processors(pretrained_path=...)`` rebuilds them with their statistics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import (
    AbsoluteActionsProcessorStep,
    ProcessorStep,
    ProcessorStepRegistry,
    RelativeActionsProcessorStep,
)
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_xekbc.datasets import PREVIOUS_STATE
from lerobot_xekbc.datasets.reader import EMBODIMENT, embodiment_ids
from lerobot_xekbc.policy.normalisation import JointStepNormaliser, JointStepStatistics, StatisticsError

# Keys the pre-processor hands the policy besides observation.state (the normalised q_t).
OBS_PREVIOUS_STATE = PREVIOUS_STATE  # q_(t-1): the dataset's column, or split off a two-frame window
OBS_VELOCITY = "observation.xekbc_velocity"  # normalised q_t - q_(t-1), when a window was given
OBS_SCALED_STATE = "observation.xekbc_scaled_state"  # q_t in velocity units, for the next call's velocity
MEAN_STEP = "xekbc_mean_step"  # complementary data: the normalised mean demonstrated step (A,) or (B, A)


def _observation(transition: EnvTransition) -> dict[str, Any]:
    return dict(transition.get(TransitionKey.OBSERVATION) or {})


@ProcessorStepRegistry.register("xekbc_observation_window")
@dataclass
class ObservationWindowStep(ProcessorStep):
    """Splits a two-frame window (B, 2, A) of ``observation.state`` into q_t (``observation.state``)
    and q_(t-1); a single frame (B, A) passes unchanged: with the dataset's q_(t-1) column beside it
    while training, alone at run time (the policy keeps the previous one)."""

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = _observation(transition)
        state = observation.get(OBS_STATE)
        if state is None or state.ndim != 3:
            return transition
        observation[OBS_STATE], observation[OBS_PREVIOUS_STATE] = state[:, -1], state[:, 0]
        return {**transition, TransitionKey.OBSERVATION: observation}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@ProcessorStepRegistry.register("xekbc_state_noise")
@dataclass
class StateNoiseStep(ProcessorStep):
    """While training (a window with its action), perturbs q_t and q_(t-1) independently by
    N(0, ``std``²) in the dataset's units (one value for every entry, or one per entry: the policy's
    ``state_noise_std`` in rad converted by ``normalisation.state_noise``); the action stays the
    demonstrated q_(t+1), so the policy learns the step back to the demonstration from off-path
    states and not to trust a velocity that disagrees with them."""

    std: float | list[float] = 0.0

    def _std(self, like: Tensor) -> Tensor | float:
        if isinstance(self.std, (list, tuple)):
            return torch.as_tensor(self.std, dtype=like.dtype, device=like.device)
        return float(self.std)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = _observation(transition)
        stds = self.std if isinstance(self.std, (list, tuple)) else [self.std]
        if (
            not any(s > 0 for s in stds)
            or transition.get(TransitionKey.ACTION) is None
            or OBS_PREVIOUS_STATE not in observation
        ):
            return transition
        q, q_previous = observation[OBS_STATE], observation[OBS_PREVIOUS_STATE]
        std = self._std(q)
        observation[OBS_STATE] = q + std * torch.randn_like(q)
        observation[OBS_PREVIOUS_STATE] = q_previous + std * torch.randn_like(q_previous)
        return {**transition, TransitionKey.OBSERVATION: observation}

    def get_config(self) -> dict[str, Any]:
        return {"std": list(self.std) if isinstance(self.std, (list, tuple)) else self.std}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@ProcessorStepRegistry.register("xekbc_state_cache")
@dataclass
class StateCacheStep(RelativeActionsProcessorStep):
    """LeRobot's relative-action step (disabled: it caches q_t for the post-processor), also caching
    the frame's ``observation.embodiment`` when it has one, so that the post-processor maps the step
    back with that robot's statistics and limits."""

    _last_body: Tensor | None = field(default=None, init=False, repr=False)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        body = _observation(transition).get(EMBODIMENT)
        self._last_body = body[:, -1] if body is not None and body.ndim == 3 else body
        return super().__call__(transition)

    def get_cached_body(self) -> Tensor | None:
        """The last frame's ``observation.embodiment`` (B, E), or None."""
        return self._last_body


def robot_rows(body: Tensor | None, statistics: JointStepStatistics, where: str) -> Tensor:
    """Each frame's row of per-robot statistics (B,): the robot its ``observation.embodiment``'s
    one-hot id names (``datasets.reader.embodiment_vector``); a body with no id (a robot outside the
    set, ``datasets.placement``) takes the row after the set's, when the statistics have one."""
    rows = statistics.robots
    if body is None:
        raise StatisticsError(
            f"{where}: statistics of {rows} robots need each frame's '{EMBODIMENT}' (which robot it is)"
        )
    ids = embodiment_ids(body.shape[-1], statistics.state_low.shape[-1])
    one_hot = body[..., : max(ids, 0)]
    named = ((one_hot == 1).sum(dim=-1) == 1) & ((one_hot == 0).sum(dim=-1) == ids - 1)
    unnamed = (one_hot == 0).all(dim=-1) & (rows == ids + 1)
    if ids < 1 or rows not in (ids, ids + 1) or not torch.all(named | unnamed):
        raise StatisticsError(
            f"{where}: '{EMBODIMENT}' does not name one of the policy's robots by its one-hot id; a robot "
            "outside its set needs its own statistics (xekbc sim-eval --zero-shot)"
        )
    return torch.where(unnamed, torch.full_like(one_hot.argmax(dim=-1), ids), one_hot.argmax(dim=-1))


@dataclass
class _StatisticsStep(ProcessorStep):
    """A step holding the policy's statistics, saved in the processor's safetensors file."""

    statistics: JointStepStatistics | None = None
    _normaliser: JointStepNormaliser | None = field(default=None, init=False, repr=False)

    def normaliser(self, like: Tensor) -> JointStepNormaliser:
        """The normaliser, its statistics on ``like``'s device."""
        if self.statistics is None:
            raise StatisticsError(
                f"{self._registry_name}: no dataset statistics; make the processors with the dataset's "
                "statistics or load them from a checkpoint"
            )
        if self._normaliser is None or self._normaliser.statistics.state_low.device != like.device:
            self.statistics = self.statistics.to(like.device)
            self._normaliser = JointStepNormaliser(self.statistics)
        return self._normaliser

    def state_dict(self) -> dict[str, Tensor]:
        return {} if self.statistics is None else self.statistics.state_dict()

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        self.statistics = JointStepStatistics.from_state_dict(state)
        self._normaliser = None

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@ProcessorStepRegistry.register("xekbc_joint_normalizer")
@dataclass
class JointNormalizerStep(_StatisticsStep):
    """q_t to [-1, 1], q_t - q_(t-1) by the velocity scale, the action to the joint step
    a_t = action - q_t in [-1, 1]; adds the normalised mean step for the policy's search. Statistics
    of several robots (a cross-embodiment dataset's) normalise each frame with its robot's row."""

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = _observation(transition)
        q = observation.get(OBS_STATE)
        if q is None:
            return transition
        normaliser = self.normaliser(q)
        robots = normaliser.statistics.robots
        if robots:
            rows = robot_rows(observation.get(EMBODIMENT), normaliser.statistics, self._registry_name)
            normaliser = JointStepNormaliser(normaliser.statistics.of_robots(rows.to(q.device)))
        previous = observation.pop(OBS_PREVIOUS_STATE, None)
        observation[OBS_STATE] = normaliser.position(q)
        observation[OBS_SCALED_STATE] = normaliser.scaled_position(q)
        if previous is not None:
            observation[OBS_VELOCITY] = normaliser.velocity(q, previous)
        result = {**transition, TransitionKey.OBSERVATION: observation}
        action = transition.get(TransitionKey.ACTION)
        if action is not None:
            result[TransitionKey.ACTION] = normaliser.step(action - q)
        complementary = dict(transition.get(TransitionKey.COMPLEMENTARY_DATA) or {})
        complementary[MEAN_STEP] = normaliser.mean_step()
        result[TransitionKey.COMPLEMENTARY_DATA] = complementary
        return result


@ProcessorStepRegistry.register("xekbc_joint_target")
@dataclass
class JointTargetStep(_StatisticsStep, AbsoluteActionsProcessorStep):
    """The policy's normalised joint step to the absolute target q_t + a_t: the step clipped to what
    each joint travels in one frame at its speed limit (``clip_to_speed_limits``, at the training
    data's frame rate, as a LeRobot follower's ``max_relative_target`` bounds a goal's distance from
    the present position), the target to the joint limits (``clip_to_joint_limits``), where the
    dataset stated them; in the dataset's units (an SO-101 dataset's degrees are clipped in degrees).

    With statistics of several robots, each frame's robot is the one its ``observation.embodiment``,
    cached by the pre-processor's ``StateCacheStep``, names: its step range and its limits apply.

    q_t is the state LeRobot's ``RelativeActionsProcessorStep`` of the pre-processor cached on this
    tick (``relative_step``, which LeRobot reconnects when it loads the processors). That step stays
    disabled (the normaliser makes the step relative), so LeRobot's rollout, which refuses enabled
    relative steps because it re-anchors cached chunks, runs this one-action-per-tick policy.
    """

    clip_to_joint_limits: bool = True
    clip_to_speed_limits: bool = True

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        if action is None:
            return transition
        q = self.relative_step.get_cached_state() if self.relative_step is not None else None
        if q is None:
            raise StatisticsError(
                "xekbc_joint_target: no state cached by the pre-processor; run it on the observation first"
            )
        normaliser = self.normaliser(action)
        robots = normaliser.statistics.robots
        if robots:
            body = (
                self.relative_step.get_cached_body()
                if isinstance(self.relative_step, StateCacheStep)
                else None
            )
            rows = robot_rows(body, normaliser.statistics, self._registry_name).to(action.device)
            statistics = normaliser.statistics.of_robots(rows)
            normaliser = JointStepNormaliser(statistics.over_time() if action.ndim == 3 else statistics)
        q = q.to(device=action.device, dtype=action.dtype)
        step = normaliser.unstep(action)
        if self.clip_to_speed_limits:
            step = normaliser.clip_step(step)
        target = step + (q.unsqueeze(-2) if action.ndim == 3 else q)
        if self.clip_to_joint_limits and normaliser.statistics.knows_joint_limits:
            target = normaliser.clip(target)
        return {**transition, TransitionKey.ACTION: target}

    def get_config(self) -> dict[str, Any]:
        return {
            "clip_to_joint_limits": self.clip_to_joint_limits,
            "clip_to_speed_limits": self.clip_to_speed_limits,
        }


def statistics_steps(*pipelines: Any) -> list[_StatisticsStep]:
    """The steps of processor pipelines that hold the policy's statistics (the joint normaliser and
    the joint target), in pipeline order: what a new robot's statistics row is loaded into."""
    return [step for pipeline in pipelines for step in pipeline.steps if isinstance(step, _StatisticsStep)]
