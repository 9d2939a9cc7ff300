"""Converting an ``xekbc_ibc`` checkpoint that keeps its statistics as model buffers (and selects its
counter-examples by three fraction/std pairs) into today's format: statistics in the processors'
files, one ``counter_examples`` choice. The converted checkpoint chooses the same actions.

    python -m lerobot_xekbc.policy.migration OLD_CHECKPOINT NEW_CHECKPOINT
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import torch

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.outputs import atomic_output
from lerobot_xekbc.policy.normalisation import JointStepStatistics

CONFIG_FILE, TRAIN_CONFIG_FILE, WEIGHTS_FILE = "config.json", "train_config.json", "model.safetensors"
# Old buffer -> statistics field.
BUFFERS = {
    "state_low": "state_low",
    "state_high": "state_high",
    "velocity_scale": "velocity_scale",
    "action_low": "step_low",
    "action_high": "step_high",
    "action_mean": "step_mean",
    "joint_lower": "joint_lower",
    "joint_upper": "joint_upper",
}
# Old fraction/std pairs -> counter_examples type.
PAIRS = {
    "local": ("local_negative_fraction", "local_negative_std"),
    "batch": ("batch_negative_fraction", "batch_negative_std"),
    "model": ("model_negative_fraction", "model_negative_std"),
}


class MigrationError(XekbcError, ValueError):
    """A folder is not a convertible xekbc_ibc checkpoint."""


def migrate_policy_config(policy: dict) -> dict:
    """An ``xekbc_ibc`` config dictionary with the old fraction/std pairs as one ``counter_examples``."""
    policy = dict(policy)
    chosen = {"type": "uniform"}
    for kind, (fraction_key, std_key) in PAIRS.items():
        fraction, std = policy.pop(fraction_key, 0.0), policy.pop(std_key, None)
        if fraction and fraction > 0:
            chosen = {"type": kind, "fraction": fraction} | ({"std": std} if std is not None else {})
    policy.setdefault("counter_examples", chosen)
    return policy


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise MigrationError(f"{path}: not readable as JSON ({err})") from None


def migrate_checkpoint(source: str | Path, destination: str | Path) -> Path:
    """Write ``source``'s converted checkpoint to ``destination`` (whole or not at all)."""
    from lerobot.configs.policies import PreTrainedConfig
    from safetensors.torch import load_file, save_file

    import lerobot_xekbc.policy  # noqa: F401  (registers the policy type)
    from lerobot_xekbc.policy.processor_xekbc_ibc import make_xekbc_ibc_pre_post_processors

    source, destination = Path(source), Path(destination)
    config_data = _read_json(source / CONFIG_FILE)
    if config_data.get("type") != "xekbc_ibc":
        raise MigrationError(f"{source / CONFIG_FILE}: not an xekbc_ibc checkpoint")
    try:
        tensors = load_file(str(source / WEIGHTS_FILE))
    except (OSError, RuntimeError) as err:
        raise MigrationError(f"{source / WEIGHTS_FILE}: not readable ({err})") from None
    missing = [key for key in BUFFERS if key not in tensors]
    if missing:
        raise MigrationError(f"{source / WEIGHTS_FILE}: no statistics buffers ({', '.join(missing)})")
    statistics = JointStepStatistics.from_state_dict({BUFFERS[k]: tensors.pop(k) for k in BUFFERS})
    config_data = migrate_policy_config(config_data)
    with atomic_output(destination) as staging:
        staging.mkdir(parents=True)
        (staging / CONFIG_FILE).write_text(json.dumps(config_data, indent=4))
        save_file(tensors, str(staging / WEIGHTS_FILE), metadata={"format": "pt"})
        if (source / TRAIN_CONFIG_FILE).is_file():
            train = _read_json(source / TRAIN_CONFIG_FILE)
            if isinstance(train.get("policy"), dict):
                train["policy"] = migrate_policy_config(train["policy"])
            (staging / TRAIN_CONFIG_FILE).write_text(json.dumps(train, indent=4))
        for other in source.iterdir():
            keep = other.is_file() and other.name not in (CONFIG_FILE, TRAIN_CONFIG_FILE, WEIGHTS_FILE)
            if keep and not other.name.startswith("policy_"):
                shutil.copy2(other, staging / other.name)
        config = PreTrainedConfig.from_pretrained(staging)
        pre, post = make_xekbc_ibc_pre_post_processors(config, statistics=statistics)
        pre.save_pretrained(staging)
        post.save_pretrained(staging)
    return destination


def main(argv: list[str] | None = None) -> int:
    """Command line: ``OLD NEW``; errors print as one line with exit status 2."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(
            "usage: python -m lerobot_xekbc.policy.migration OLD_CHECKPOINT NEW_CHECKPOINT", file=sys.stderr
        )
        return 2
    try:
        print(migrate_checkpoint(args[0], args[1]))
    except XekbcError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    torch.set_grad_enabled(False)
    sys.exit(main())
