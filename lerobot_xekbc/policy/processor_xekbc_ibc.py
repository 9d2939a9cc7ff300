"""Pre/post-processors of ``xekbc_ibc``: where its normalisation lives.

Everything is in the dataset's units (radians, or an SO-101 dataset's degrees and gripper values): the
statistics, the joint limits and the state noise are converted into them where the processors are
made (``normalisation``), so no step assumes radians.

Pre-processor: rename, batch, device, the two-frame window split, the training state noise, LeRobot's
relative-action step (disabled: ``StateCacheStep`` caches q_t, and the body of a cross-embodiment
dataset's frame, for the post-processor), LeRobot's normaliser
(identity: kept so that ``lerobot-train``'s overrides find it), and our joint normaliser (q_t, the
velocity, and the step a_t = action - q_t). Post-processor: LeRobot's unnormaliser (identity), our
joint target (q_t + a_t, clipped to the joint limits), for a dataset of one robot card with collision
geometry that target through the card's collision guard (out of the floor and of the robot itself),
and back to the CPU.

LeRobot's normaliser scales each dataset feature by that feature's statistics; the policy's inputs
are the step a_t = action - q_t and the velocity (q_t - q_(t-k)) / k, which are not dataset features, with
ranges widened for the training noise. Those statistics live in our own registered steps, saved with
the checkpoint's processor files and restored by ``make_pre_post_processors(pretrained_path=...)``.
"""

from __future__ import annotations

import logging
from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_xekbc.datasets import PREVIOUS_STATE, TIMESTAMP, DatasetInfo
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.lerobot_units import card_units
from lerobot_xekbc.policy.collision_guard_step import CollisionGuardStep
from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig
from lerobot_xekbc.policy.normalisation import (
    JointStepStatistics,
    dataset_info,
    fit_statistics,
    state_noise,
    units_of,
)
from lerobot_xekbc.policy.processor_steps import (
    JointNormalizerStep,
    JointTargetStep,
    ObservationWindowStep,
    StateCacheStep,
    StateNoiseStep,
)

logger = logging.getLogger(__name__)


def statistics_for(
    config: XekbcIBCConfig, dataset_stats: dict[str, Any] | None, dataset_meta: Any = None
) -> JointStepStatistics | None:
    """The policy's statistics from LeRobot's dataset statistics and metadata, or None without them."""
    return _statistics(config, dataset_stats, dataset_info(dataset_meta))


def _statistics(
    config: XekbcIBCConfig, dataset_stats: dict[str, Any] | None, info: DatasetInfo | None
) -> JointStepStatistics | None:
    if not dataset_stats:
        return None
    dof = config.robot_state_feature.shape[0]
    return fit_statistics(dataset_stats, dof, noise_at_rate(config, info), config.bound_margin, info)


def noise_at_rate(config: XekbcIBCConfig, info: DatasetInfo | None) -> float:
    """``state_noise_std`` (rad) at the dataset's frame rate (``XekbcIBCConfig.state_noise_at``)."""
    return config.state_noise_at(info.fps if info is not None else None)


def noise_std_for(config: XekbcIBCConfig, info: DatasetInfo | None) -> float | list[float]:
    """The state noise step's std: the noise (rad) at the dataset's rate as it is for a dataset of
    joint angles, one value per entry in the dataset's units for any other (``normalisation.state_noise``)."""
    std = noise_at_rate(config, info)
    if info is None or units_of(info).radians:
        return std
    dof = config.robot_state_feature.shape[0]
    return [float(v) for v in state_noise(std, info, dof)]


class VelocityFramesError(XekbcError, ValueError):
    """The dataset's previous-state column and the policy's velocity span different frames."""


def check_velocity_frames(config: XekbcIBCConfig, info: DatasetInfo | None) -> None:
    """With ``previous_state="column"`` the dataset's column must hold q_(t-k) for the policy's k."""
    if info is None or config.previous_state != "column" or PREVIOUS_STATE not in info.features:
        return
    if info.velocity_frames != config.velocity_frames:
        raise VelocityFramesError(
            f"{info.root}: its '{PREVIOUS_STATE}' column holds q_(t-{info.velocity_frames}) (built with "
            f"--velocity-frames {info.velocity_frames}) and the policy's velocity_frames is "
            f"{config.velocity_frames}; train with --policy.velocity_frames={info.velocity_frames}, "
            f"or rebuild the dataset with --velocity-frames {config.velocity_frames}"
        )


def longest_episode_seconds(info: DatasetInfo | None, dataset_stats: dict[str, Any] | None) -> float | None:
    """The dataset's longest episode (s): its episodes' lengths over its frame rate, else the largest
    ``timestamp`` in its statistics plus one frame; None where neither is known."""
    if info is not None:
        episodes = getattr(info.meta, "episodes", None)
        if episodes is not None and "length" in getattr(episodes, "column_names", ()):
            return float(max(episodes["length"])) / info.fps
    stamp = (dataset_stats or {}).get(TIMESTAMP, {}).get("max")
    if stamp is None:
        return None
    frame = 1.0 / info.fps if info is not None else 0.0
    return float(torch.as_tensor(stamp).max()) + frame


def collision_guard_step(
    config: XekbcIBCConfig, info: DatasetInfo | None, state_cache: StateCacheStep
) -> CollisionGuardStep | None:
    """The post-processor's collision guard for the dataset's robot, or None: with ``collision_guard``
    off, without dataset metadata, for a cross-embodiment dataset (its rows are several robots' shared
    vector; not guarded here), or where the dataset names no bundled card whose units it holds."""
    if not config.collision_guard or info is None or info.cross_embodiment:
        return None
    name = info.robot
    if not name:
        return None
    from lerobot_xekbc.kinematics.cards import load_card

    try:
        card = load_card(name)
    except XekbcError as err:
        logger.warning("%s: no collision guard in the post-processor: %s", info.root, err)
        return None
    if card.human_spec is not None:
        return None
    units, own = units_of(info), card_units(card)
    if (units.names, units.joint_names, units.label) != (own.names, own.joint_names, own.label):
        logger.warning(
            "%s: no collision guard in the post-processor: its entries %s (%s) are not those of card '%s' "
            "%s (%s)",
            info.root,
            list(units.names),
            units.label,
            name,
            list(own.names),
            own.label,
        )
        return None
    return CollisionGuardStep(
        robot=name, margin=config.collision_margin, fps=info.fps, relative_step=state_cache
    )


def make_xekbc_ibc_pre_post_processors(
    config: XekbcIBCConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    dataset_meta: Any = None,
    statistics: JointStepStatistics | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """The processors of a new policy. ``dataset_stats`` are LeRobot's (``stats.json``); the dataset's
    metadata (``dataset_meta``, or the one ``make_policy`` leaves on the config) gives its joint limits
    and, when the statistics lack the joint steps, its frames. ``statistics`` replaces both. For a
    dataset of one robot card with collision geometry the post-processor guards the targets
    (``collision_guard_step``)."""
    meta = dataset_meta if dataset_meta is not None else getattr(config, "_runtime_dataset_meta", None)
    info = dataset_info(meta)
    config.follow_dataset(  # an unset k: the column's; an unset clock: the dataset's rate and longest episode
        info.column_frames if info is not None else None,
        info.fps if info is not None else None,
        longest_episode_seconds(info, dataset_stats),
    )
    check_velocity_frames(config, info)
    if statistics is None:
        statistics = _statistics(config, dataset_stats, info)
    defaults = make_default_policy_processor_steps(config, None)
    state_cache = StateCacheStep(enabled=False)
    guard = collision_guard_step(config, info, state_cache)
    return make_policy_processor_pipelines(
        input_steps=[
            defaults.rename_observations,
            defaults.add_batch_dim,
            defaults.to_device,
            ObservationWindowStep(),
            StateNoiseStep(std=noise_std_for(config, info)),
            state_cache,
            defaults.normalize,
            JointNormalizerStep(statistics=statistics),
        ],
        output_steps=[
            defaults.unnormalize,
            JointTargetStep(
                statistics=statistics,
                relative_step=state_cache,
                clip_to_joint_limits=config.clip_to_joint_limits,
                clip_to_speed_limits=config.clip_to_speed_limits,
            ),
            *([guard] if guard is not None else []),
            defaults.to_cpu,
        ],
    )
