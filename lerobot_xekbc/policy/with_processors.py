"""An ``xekbc_ibc`` policy together with its pre/post-processors, for code that trains or runs it in
this process on raw joint positions (tests, benchmarks, in-process rollouts), as ``lerobot-train`` and
LeRobot's evaluation do: raw batches in, absolute joint targets out (both in the dataset's units)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig
from lerobot_xekbc.policy.modeling_xekbc_ibc import XekbcIBCPolicy
from lerobot_xekbc.policy.normalisation import JointStepNormaliser, StatisticsError
from lerobot_xekbc.policy.processor_steps import JointNormalizerStep
from lerobot_xekbc.policy.processor_xekbc_ibc import make_xekbc_ibc_pre_post_processors


class PolicyWithProcessors:
    """``policy`` behind ``pre`` and ``post``; ``forward``, ``select_action``, ``reset``, ``train``,
    ``eval``, ``parameters`` and ``config`` as on the policy itself."""

    def __init__(self, policy: XekbcIBCPolicy, pre: Any, post: Any) -> None:
        self.policy, self.pre, self.post = policy, pre, post

    @classmethod
    def for_dataset(cls, config: XekbcIBCConfig, dataset_meta: Any) -> PolicyWithProcessors:
        """A new policy and processors fitted to the dataset of LeRobot's ``dataset_meta``."""
        policy = XekbcIBCPolicy(config)
        pre, post = make_xekbc_ibc_pre_post_processors(config, dataset_meta.stats, dataset_meta)
        return cls(policy, pre, post)

    @classmethod
    def from_pretrained(cls, path: str | Path, device: str = "cpu") -> PolicyWithProcessors:
        """A saved checkpoint, loaded with LeRobot's own code."""
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import make_pre_post_processors

        config = PreTrainedConfig.from_pretrained(path)
        config.device = device
        policy = XekbcIBCPolicy.from_pretrained(path, config=config)
        pre, post = make_pre_post_processors(
            policy.config,
            pretrained_path=str(path),
            preprocessor_overrides={"device_processor": {"device": device}},
        )
        return cls(policy, pre, post)

    @property
    def normaliser(self) -> JointStepNormaliser:
        """The joint normaliser of the pre-processor (its statistics)."""
        step = next((s for s in self.pre.steps if isinstance(s, JointNormalizerStep)), None)
        if step is None or step.statistics is None:
            raise StatisticsError("the pre-processor has no xekbc_ibc joint normaliser with statistics")
        return JointStepNormaliser(step.statistics)

    @property
    def config(self) -> XekbcIBCConfig:
        """The policy's configuration."""
        return self.policy.config

    def parameters(self) -> Iterator[nn.Parameter]:
        """The policy's trainable parameters."""
        return self.policy.parameters()

    def train(self, mode: bool = True) -> PolicyWithProcessors:
        """Training mode (the pre-processor perturbs the states of batches that carry an action)."""
        self.policy.train(mode)
        return self

    def eval(self) -> PolicyWithProcessors:
        """Evaluation mode."""
        return self.train(False)

    def reset(self) -> None:
        """A new episode: the policy forgets its previous frame."""
        self.policy.reset()

    def update(self) -> None:
        """The policy's own ``update``, after an optimiser step (as ``lerobot-train`` calls it)."""
        self.policy.update()

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """InfoNCE of a raw batch (two-frame windows of observation.state, absolute actions)."""
        return self.policy.forward(self.pre(batch))

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """The absolute joint target (B, A) for a raw observation (one frame or a two-frame window)."""
        return self.post(self.policy.select_action(self.pre(batch)))

    def save_pretrained(self, folder: str | Path) -> None:
        """The policy and both processors, as a LeRobot checkpoint folder."""
        self.policy.save_pretrained(folder)
        self.pre.save_pretrained(folder)
        self.post.save_pretrained(folder)
