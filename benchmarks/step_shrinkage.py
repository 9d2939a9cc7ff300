"""How much of the demonstrated joint step a checkpoint takes on its robot's own frames, teacher
forced: the median of |predicted step| / |demonstrated step| and of the predicted step's projection
on the demonstrated one (1 = the whole step). A policy whose steps fall short completes the path late
in closed loop (a pace above 1). Works for a one-robot checkpoint and for one of a cross-embodiment
dataset (its robot's frames go into the shared vector with its body). ``--inference minimum`` runs
a quadratic-energy checkpoint with its exact argmin mu(s) instead of the search it was saved with.
Run:

    .venv/bin/python benchmarks/step_shrinkage.py CKPT [CKPT ...] --dataset ROBOT_DATASET [--inference minimum]
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np
import torch

from lerobot_xekbc.datasets import ACTION, PREVIOUS_STATE, STATE, read_frames, read_info
from lerobot_xekbc.datasets.reader import EMBODIMENT
from lerobot_xekbc.policy.configuration_xekbc_ibc import INFERENCE_METHODS
from lerobot_xekbc.policy.normalisation import units_of
from lerobot_xekbc.sim.checkpoint import read_checkpoint


def step_shrinkage(checkpoint: Path, dataset: Path, inference: str | None = None) -> tuple[float, float]:
    """(median |predicted| / |demonstrated|, median projection) of the checkpoint's steps, searched
    as the checkpoint says or by ``inference``."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    info = read_checkpoint(checkpoint)
    config = PreTrainedConfig.from_pretrained(checkpoint)
    if inference is not None:
        config.inference = inference
    policy = get_policy_class(config.type).from_pretrained(checkpoint, config=config).eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    robot = read_info(dataset).robot
    place = info.robots[robot] if info.robots else None
    frames = read_frames(read_info(dataset), (STATE, ACTION, PREVIOUS_STATE))
    q, demonstrated = frames[STATE], frames[ACTION] - frames[STATE]

    units = units_of(read_info(dataset))  # a merged policy speaks chain radians

    def tensor(values: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(place.shared(units.to_chain(values)) if place else values, dtype=torch.float32)

    observation = {STATE: tensor(q), PREVIOUS_STATE: tensor(frames[PREVIOUS_STATE]), "task": [""] * len(q)}
    if place is not None and EMBODIMENT in (policy.config.input_features or {}):
        observation[EMBODIMENT] = torch.as_tensor(np.repeat(place.embodiment[None], len(q), axis=0))
    torch.manual_seed(0)
    policy.reset()
    with torch.no_grad():
        target = post(policy.select_action(pre(observation))).numpy()
    predicted = (units.from_chain(place.joints(target)) if place else target) - q
    size = np.maximum((demonstrated**2).sum(axis=1), 1e-12)
    ratio = np.linalg.norm(predicted, axis=1) / np.sqrt(size)
    projection = (predicted * demonstrated).sum(axis=1) / size
    return float(np.median(ratio)), float(np.median(projection))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path, nargs="+", metavar="CKPT")
    parser.add_argument("--dataset", type=Path, required=True, metavar="ROOT", help="the robot's own dataset")
    parser.add_argument(
        "--inference", choices=INFERENCE_METHODS, help="the search to run (default: the checkpoint's)"
    )
    args = parser.parse_args()
    logging.getLogger("lerobot").setLevel(logging.ERROR)
    print("| checkpoint | inference | median abs. ratio | median projection |\n|---|---|---:|---:|")
    for checkpoint in args.checkpoints:
        ratio, projection = step_shrinkage(checkpoint, args.dataset, args.inference)
        print(f"| {checkpoint} | {args.inference or 'as saved'} | {ratio:.3f} | {projection:.3f} |")


if __name__ == "__main__":
    main()
