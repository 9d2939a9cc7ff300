"""The yardstick of a rollout that never moves: the aligned distance / path size and pace
(``sim.metrics.following``) of an end effector held at the episode's first frame, for each dataset
given. A policy that does no better than this has not followed at all. Run:

    .venv/bin/python benchmarks/hold_still.py ROOT [ROOT ...] [--episode 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.sim.metrics import following, reference_positions
from lerobot_xekbc.sim.reference import load_reference


def hold_still(root: Path, episode: int = 0) -> tuple[str, float, float]:
    """(robot, aligned distance / path size, pace) of holding the first frame for the episode's length."""
    reference = load_reference(root, episode)
    card = load_card(reference.robot)
    path = reference_positions(reference, card.model)
    held = np.repeat(path[:1], len(path), axis=0)
    track = following(held, path, reference.steps)
    return card.name, track.aligned, track.pace


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", type=Path, nargs="+", metavar="ROOT")
    parser.add_argument("--episode", type=int, default=0)
    args = parser.parse_args()
    print("| dataset | robot | aligned distance / path size | pace |\n|---|---|---:|---:|")
    for root in args.datasets:
        robot, aligned, pace = hold_still(root, args.episode)
        print(f"| {root} | {robot} | {aligned:.3f} | {pace:.2f} |")


if __name__ == "__main__":
    main()
