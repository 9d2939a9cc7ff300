"""Every field of the xekbc_ibc configuration is described in its class's ``Args:``, as LeRobot's are,
and a JSON config spells the counter-example choice as LeRobot's parser reads it."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest
from lerobot.configs.policies import PreTrainedConfig

from lerobot_xekbc.policy import XekbcIBCConfig
from lerobot_xekbc.policy.counter_examples import (
    BatchCounterExamples,
    CounterExampleConfig,
    LocalCounterExamples,
    ModelCounterExamples,
)


def _documented(cls: type) -> set[str]:
    """Names with an entry in the ``Args:`` section of ``cls``'s docstring."""
    text = (cls.__doc__ or "").split("Args:", 1)
    return set(re.findall(r"^\s{8}(\w+):", text[1], flags=re.MULTILINE)) if len(text) == 2 else set()


def _own_fields(cls: type, base: type) -> set[str]:
    inherited = {f.name for f in dataclasses.fields(base)}
    return {f.name for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")} - inherited


@pytest.mark.parametrize(
    ("cls", "base"),
    [
        (XekbcIBCConfig, PreTrainedConfig),
        (LocalCounterExamples, CounterExampleConfig),
        (BatchCounterExamples, CounterExampleConfig),
        (ModelCounterExamples, CounterExampleConfig),
    ],
)
def test_every_field_has_an_args_entry(cls: type, base: type) -> None:
    fields = _own_fields(cls, base) | (
        {"n_obs_steps", "normalization_mapping"} if cls is XekbcIBCConfig else set()
    )
    assert fields and fields <= _documented(cls), sorted(fields - _documented(cls))


def test_a_json_config_chooses_its_counter_examples(tmp_path: Path) -> None:
    from lerobot.configs.types import FeatureType, PolicyFeature

    feature = {"type": FeatureType.STATE.value, "shape": [3]}
    spec = {
        "type": "xekbc_ibc",
        "input_features": {"observation.state": feature},
        "output_features": {"action": {"type": FeatureType.ACTION.value, "shape": [3]}},
        "counter_examples": {"type": "batch", "fraction": 0.25},
    }
    (tmp_path / "config.json").write_text(json.dumps(spec))
    config = PreTrainedConfig.from_pretrained(tmp_path)
    assert config.counter_examples == BatchCounterExamples(fraction=0.25, std=0.05)
    assert config.input_features["observation.state"] == PolicyFeature(type=FeatureType.STATE, shape=(3,))
    config.save_pretrained(tmp_path / "again")
    saved = json.loads((tmp_path / "again" / "config.json").read_text())
    assert saved["counter_examples"] == {"type": "batch", "fraction": 0.25, "std": 0.05}
