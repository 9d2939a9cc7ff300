"""Pre/post-processors of ``xekbc_ibc``: LeRobot's default pipelines (rename, batch, device,
identity normalisation); the policy normalises with its own saved statistics."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig


def make_xekbc_ibc_pre_post_processors(
    config: XekbcIBCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_default_pre_post_processors(config, dataset_stats)
