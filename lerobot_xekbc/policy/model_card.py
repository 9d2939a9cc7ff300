"""The Hub model card of an ``xekbc_ibc`` policy: how to install the plugin it needs and what it expects,
in place of LeRobot's generic card for a policy type it does not know."""

from __future__ import annotations

from typing import Any

from huggingface_hub import ModelCard, ModelCardData

from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig

PLUGIN = "lerobot_policy_xekbc"

TEMPLATE = """---
{card_data}
---

# xekbc_ibc policy{title_suffix}

Implicit behavioral cloning of joint motion (X-EKBC, §3.4.2): an energy E(s, a) over the state
s_t = (q_t, {velocity}) and the joint step a_t = q_(t+1) - q_t, minimised at every control step.
Trained with [LeRobot](https://github.com/huggingface/lerobot){dataset_line}.

## Install

This policy type comes from a LeRobot plugin; LeRobot finds it once it is installed:

```bash
pip install {plugin}
```

## What it expects

| | feature | shape | units |
|---|---|---|---|
| input | `observation.state` | {state_shape} | joint positions, {units}{joint_names} |
| output | `action` | {action_shape} | absolute joint targets q_(t+1), {units} |

- One frame per call is enough: the policy keeps {kept} for the velocity, and `reset()`
  forgets {them} at the start of an episode. A two-frame window (batch, 2, joints) of q_(t-{frames}) and
  q_t works as well.{clock}
- The pre-processor normalises with the training data's statistics (saved in this repository's
  processor files); the post-processor clips the chosen step to one frame's travel at the joint
  speed limits {speed_limits}, adds it to q_t and clips to the joint limits {limits}. The policy
  steps once per frame of its training data: run it at that rate.
- Energy: `{energy}`, {layers} hidden layers of {width}; counter-examples: `{counter_examples}`
  ({negatives} per sample); inference: `{inference}` with {samples} samples x {iterations} rounds.

## Use

```python
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()
path = "{repo_id}"
config = PreTrainedConfig.from_pretrained(path)
policy = get_policy_class(config.type).from_pretrained(path, config=config)
pre, post = make_pre_post_processors(policy.config, pretrained_path=path)
policy.reset()
target = post(policy.select_action(pre({{"observation.state": q}})))  # q: (1, joints) tensor, {units_short}
```

## Training
{training}
"""


def _clock(config: XekbcIBCConfig) -> str:
    """The card's line on the clock input, empty without one."""
    if not getattr(config, "clock_input", False):
        return ""
    span = f"{config.clock_seconds:g} s" if config.clock_seconds else "the longest training episode"
    rate = f"{config.clock_fps:g} Hz" if config.clock_fps else "the training data's rate"
    return (
        f"\n- The energy also takes the time since `reset()` over {span}, counted in calls at {rate}: "
        "call `reset()` when an episode starts and the policy once per frame."
    )


def _names(dataset_meta: Any) -> str:
    names = (getattr(dataset_meta, "features", None) or {}).get("observation.state", {}).get("names")
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    return f" ({', '.join(str(n) for n in names)})" if names else ""


def _units(dataset_meta: Any) -> tuple[str, str]:
    """How the training data states its joints: (table text, a word), rad unless its units say otherwise."""
    from lerobot_xekbc.policy.normalisation import dataset_info, units_of

    info = dataset_info(dataset_meta) if dataset_meta is not None else None
    units = units_of(info) if info is not None else None
    if units is None or units.radians:
        return "rad", "rad"
    gripper = ""
    if units.gripper_index is not None:
        low, high = units.gripper_range()
        gripper = f" (`{units.names[units.gripper_index]}` {low:g}..{high:g})"
    return f"LeRobot's {units.label}{gripper}", units.label


def _training(cfg: Any, dataset_meta: Any) -> str:
    lines = []
    if cfg is not None:
        lines.append(f"- {cfg.steps} steps, batch size {cfg.batch_size}, seed {cfg.seed}")
    if dataset_meta is not None:
        lines.append(
            f"- dataset: {dataset_meta.total_episodes} episodes, {dataset_meta.total_frames} frames at "
            f"{dataset_meta.fps} fps"
        )
    return "\n".join(lines) if lines else "- not recorded"


def model_card(
    config: XekbcIBCConfig,
    dataset_repo_id: str | None,
    license: str | None,  # noqa: A002
    tags: list[str] | None,
    cfg: Any = None,
    dataset_meta: Any = None,
) -> ModelCard:
    """The card for ``config`` trained on ``dataset_repo_id`` (``cfg`` and ``dataset_meta`` add the
    training schedule and the joint names when given)."""
    data = ModelCardData(
        license=license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(tags or []) | {"robotics", "lerobot", "xekbc_ibc", PLUGIN}),
        model_name="xekbc_ibc",
        datasets=dataset_repo_id,
    )
    state = config.input_features.get("observation.state")
    action = config.output_features.get("action")
    units, units_short = _units(dataset_meta)
    frames = int(getattr(config, "velocity_span", 1))
    text = TEMPLATE.format(
        velocity="q_t - q_(t-1)" if frames == 1 else f"(q_t - q_(t-{frames})) / {frames}",
        kept="the previous frame" if frames == 1 else f"the last {frames} frames",
        them="it" if frames == 1 else "them",
        frames=frames,
        units=units,
        units_short=units_short,
        card_data=data.to_yaml(),
        title_suffix=f" for {dataset_meta.robot_type}" if getattr(dataset_meta, "robot_type", None) else "",
        dataset_line=f" on [{dataset_repo_id}](https://huggingface.co/datasets/{dataset_repo_id})"
        if dataset_repo_id
        else "",
        plugin=PLUGIN,
        state_shape=tuple(state.shape) if state else "?",
        action_shape=tuple(action.shape) if action else "?",
        joint_names=_names(dataset_meta),
        limits="when the training dataset stated them" if config.clip_to_joint_limits else "(turned off)",
        speed_limits="at the training data's fps" if config.clip_to_speed_limits else "(turned off)",
        clock=_clock(config),
        energy=config.energy,
        layers=config.num_layers,
        width=config.hidden_dim,
        counter_examples=config.counter_examples.type,
        negatives=config.num_negatives,
        inference=config.inference,
        samples=config.inference_samples,
        iterations=config.inference_iterations,
        repo_id=config.repo_id or "OWNER/REPO",
        training=_training(cfg, dataset_meta),
    )
    return ModelCard(text)
