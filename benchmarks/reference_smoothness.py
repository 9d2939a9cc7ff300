"""How continuous the IMK joint trajectory is, with and without ``free_joint_inertia``.

Per robot and weight, on the bundled demo: IMK shape and joint error, the largest step of a
zero-masked joint (rad/frame), the peak joint speed over its limit, the share of joint steps against
the reference's smoothed direction of travel, and the unconverged frames. Run:

    .venv/bin/python benchmarks/reference_smoothness.py [--robot NAME ...] [--weights 0 0.001 0.01]
"""

from __future__ import annotations

import argparse

import numpy as np

from lerobot_xekbc.demonstration import load_demonstration
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.imk import IMKParams
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.retarget.retarget import RetargetParams

DIRECTION_FRAMES = 3  # the direction of travel at t is q(t+3) - q(t-3)


def backward_share(q: np.ndarray) -> float:
    """Share of joint steps q(t+1) - q(t) with a negative component along q(t+3) - q(t-3)."""
    k = DIRECTION_FRAMES
    steps = np.diff(q, axis=0)[k : -k + 1 or None]
    direction = q[2 * k :] - q[: -2 * k]
    count = min(len(steps), len(direction))
    steps, direction = steps[:count], direction[:count]
    moving = np.linalg.norm(direction, axis=1) > 1e-9
    return float(((steps[moving] * direction[moving]).sum(axis=1) < 0).mean()) if moving.any() else 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", action="append", dest="robots")
    parser.add_argument("--weights", type=float, nargs="+", default=[0.0, 0.01])
    args = parser.parse_args()
    demo = load_demonstration(bundled_demo())
    print(
        "| robot | W | IMK shape error | IMK joint error (rad) | largest free-joint step (rad/frame) "
        "| peak joint speed / limit | steps against the direction of travel | unconverged |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for robot in args.robots or ["nao", "amir", "mh5", "lbr"]:
        limit = load_card(robot).model.velocity_limit
        for weight in args.weights:
            result = retarget(demo, robot, RetargetParams(imk=IMKParams(free_joint_inertia=weight)))
            q, metrics = result.imk.q, result.metrics()["imk"]
            steps = np.abs(np.diff(q, axis=0))
            free = steps[:, ~result.mask]
            speed = (steps * result.fps / np.where(limit > 0, limit, np.inf)).max()
            print(
                f"| {robot} | {weight:g} | {metrics['shape_error']:.3f} | {metrics['joint_error']:.3f} "
                f"| {free.max() if free.size else 0.0:.3f} | {speed:.1f} | {100 * backward_share(q):.0f} % "
                f"| {metrics['unconverged_frames']} |"
            )


if __name__ == "__main__":
    main()
