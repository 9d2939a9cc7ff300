"""Retargeting speed: imitation kinematics against a plain damped-least-squares Pinocchio IK.

Both solve the same per-frame pose targets of the bundled demo (the IMK run's scaled human poses,
with the same pose weights and tolerance), warm-started from the previous frame. Run:

    .venv/bin/python benchmarks/retarget_speed.py [--robot NAME ...] [--repeats N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from lerobot_xekbc.demonstration import load_demonstration
from lerobot_xekbc.kinematics import load_card
from lerobot_xekbc.kinematics.imk import IMKParams, IMKSolver
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.retarget.targets import robot_targets

GOAL_FPS = 1000.0
GOAL_RATIO = 5.0


def dls_ik(solver: IMKSolver, targets, q0: np.ndarray, params: IMKParams) -> float:  # noqa: ANN001
    """Seconds for a plain DLS loop q += J^T (J J^T + lambda I)^-1 e over every frame."""
    model, data, tip = solver._model, solver._model.createData(), solver.robot.tip_frame_id
    base = solver._base
    q = q0.copy()
    start = time.perf_counter()
    for position, rotation in zip(targets.positions, targets.rotations):
        target = base * pin.SE3(rotation, position)
        W = solver._weights(target.rotation)
        for _ in range(params.max_inner):
            J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
            current = data.oMf[tip]
            e = W @ np.concatenate((target.translation - current.translation, pin.log3(target.rotation @ current.rotation.T)))
            if e @ e < params.tol_x**2:
                break
            WJ = W @ J
            q = solver._project(q + WJ.T @ np.linalg.solve(WJ @ WJ.T + params.lambda_x * np.eye(6), e))
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", action="append", dest="robots")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    demo = load_demonstration(bundled_demo())
    frames = demo.motion.num_frames
    params = IMKParams()
    print(f"bundled demo: {frames} frames; {args.repeats} repeats, best run reported")
    print(f"| robot | IMK frames/s | IK (Alg. 1 inner loop) frames/s | plain DLS IK frames/s | IMK / DLS time | goal met |")
    print("|---|---:|---:|---:|---:|---|")
    for name in args.robots or ["nao", "amir", "mh5", "lbr"]:
        card = load_card(name)
        targets = robot_targets(demo.motion, card)
        solver = IMKSolver(card.model, params, targets.tool_axis)
        imk_s = ik_s = dls_s = np.inf
        for _ in range(args.repeats):
            result = retarget(demo, card)
            imk_s, ik_s = min(imk_s, result.imk.seconds), min(ik_s, result.ik.seconds)
            dls_s = min(dls_s, dls_ik(solver, targets, card.home_q, params))
        imk_fps, ik_fps, dls_fps = frames / imk_s, frames / ik_s, frames / dls_s
        ratio = imk_s / dls_s
        ok = "yes" if imk_fps >= GOAL_FPS and ratio <= GOAL_RATIO else "no"
        print(f"| {name} | {imk_fps:,.0f} | {ik_fps:,.0f} | {dls_fps:,.0f} | {ratio:.1f}x | {ok} |")
    print(f"\ngoal: IMK above {GOAL_FPS:,.0f} frames/s per robot and within {GOAL_RATIO:g}x of plain IK")


if __name__ == "__main__":
    main()
