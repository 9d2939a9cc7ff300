"""Retargeting speed: the trajectory IMK, the paper's per-frame IMK (Algorithm 1) and a plain
damped-least-squares Pinocchio IK, in one run on the same CPU.

All three solve the bundled demo's per-frame pose targets (the scaled human poses, with the same
pose weights); the two IMKs also follow the joint target. The per-frame solvers warm-start from
the previous frame. The trajectory IMK's time includes its collision checks. Run:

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
from lerobot_xekbc.retarget import RetargetParams, retarget
from lerobot_xekbc.retarget.targets import robot_targets

GOAL_FPS = 1000.0


def dls_ik(solver: IMKSolver, targets, q0: np.ndarray, params: IMKParams) -> float:  # noqa: ANN001
    """Seconds for a plain DLS loop q += J^T (J J^T + lambda I)^-1 e over every frame."""
    model, data, tip = solver._model, solver._model.createData(), solver.robot.tip_frame_id
    base = solver._base
    q = q0.copy()
    start = time.perf_counter()
    for position, rotation in zip(targets.positions, targets.rotations, strict=True):
        target = base * pin.SE3(rotation, position)
        W = solver._weights(target.rotation)
        for _ in range(params.max_inner):
            J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
            current = data.oMf[tip]
            e = W @ np.concatenate(
                (target.translation - current.translation, pin.log3(target.rotation @ current.rotation.T))
            )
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
    print(f"bundled demo: {frames} frames; {args.repeats} repeats, best run reported; CPU: {cpu_model()}")
    print(
        "| robot | trajectory IMK frames/s | paper IMK (Alg. 1) frames/s | plain DLS IK frames/s | trajectory / DLS speed | goal met |"
    )
    print("|---|---:|---:|---:|---:|---|")
    for name in args.robots or ["nao", "amir", "mh5", "lbr"]:
        card = load_card(name)
        targets = robot_targets(demo.motion, card)
        solver = IMKSolver(card.model, params, targets.tool_axis)
        trajectory_s = paper_s = dls_s = np.inf
        for _ in range(args.repeats):
            trajectory_s = min(trajectory_s, retarget(demo, card).imk.seconds)
            paper_s = min(paper_s, retarget(demo, card, RetargetParams(solver="paper")).imk.seconds)
            dls_s = min(dls_s, dls_ik(solver, targets, card.home_q, params))
        trajectory_fps, paper_fps, dls_fps = frames / trajectory_s, frames / paper_s, frames / dls_s
        ok = "yes" if trajectory_fps >= GOAL_FPS and trajectory_fps > dls_fps else "no"
        print(
            f"| {name} | {trajectory_fps:,.0f} | {paper_fps:,.0f} | {dls_fps:,.0f} | {trajectory_fps / dls_fps:.2f}x | {ok} |"
        )
    print(f"\ngoal: the trajectory IMK above {GOAL_FPS:,.0f} frames/s per robot and faster than plain DLS IK")


def cpu_model() -> str:
    """The CPU's model name as lscpu reports it (speeds compare only within one run on one CPU)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


if __name__ == "__main__":
    main()
