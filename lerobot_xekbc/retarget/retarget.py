"""``retarget``: one demonstration to one robot, by IK, JAM and IMK (paper §3.3, §4.1)."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from lerobot_xekbc.demonstration import Demonstration, DemonstrationOptions, prepare
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.card_collision import card_floor, collision_model
from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.kinematics.human_fit import HumanArmMotion
from lerobot_xekbc.kinematics.imk import IMKParams, IMKSolver
from lerobot_xekbc.kinematics.trajectory import TrajectoryIMK, TrajectoryIMKParams
from lerobot_xekbc.retarget.result import Reconstruction, RetargetResult
from lerobot_xekbc.retarget.retime import retime, retime_factor
from lerobot_xekbc.retarget.targets import arm_length, robot_targets
from lerobot_xekbc.skeleton.body25 import Body25Sequence
from lerobot_xekbc.validation import Bound, check_fields

IMK_SOLVERS = ("trajectory", "paper")


@dataclass(frozen=True)
class RetargetParams:
    """Which imitation-kinematics solver makes q_IMK, its parameters, and how human angles are
    carried to the robot. ``solver="trajectory"`` (the default) solves the whole episode at once
    inside the robot's limits (``trajectory``); ``"paper"`` runs Algorithm 1 frame by frame
    (``imk``), as the paper does. The IK baseline is Algorithm 1's inner solve either way.

    Where the demonstrator moves faster than the robot may, IMK follows within the speed limits
    (the default); with ``retime`` the episode instead plays slower, by the factor that brings
    the joint target within ``retime_speed_fraction`` of every copied joint's limit (at most
    ``max_retime_factor``; beyond it the solver again follows within the limits)."""

    imk: IMKParams = field(default_factory=IMKParams)
    trajectory: TrajectoryIMKParams = field(default_factory=TrajectoryIMKParams)
    solver: str = "trajectory"
    match_axis_signs: bool = True
    retime: bool = False
    retime_speed_fraction: float = 0.9
    max_retime_factor: float = 8.0

    def __post_init__(self) -> None:
        if self.solver not in IMK_SOLVERS:
            raise XekbcError(f"IMK solver must be one of {', '.join(IMK_SOLVERS)}, not '{self.solver}'")
        check_fields(
            self,
            {
                "retime_speed_fraction": Bound(above=0.0, maximum=1.0),
                "max_retime_factor": Bound(minimum=1.0, maximum=100.0),
            },
        )

    def to_dict(self) -> dict:
        return asdict(self)


def _motion(source: Demonstration | HumanArmMotion | Body25Sequence) -> HumanArmMotion:
    if isinstance(source, HumanArmMotion):
        return source
    if isinstance(source, Demonstration):
        return source.motion
    if isinstance(source, Body25Sequence):
        return prepare(source, DemonstrationOptions()).motion
    raise TypeError(
        f"retarget needs a Demonstration, HumanArmMotion or Body25Sequence, not {type(source).__name__}"
    )


def _card(robot: str | Path | RobotCard) -> RobotCard:
    return robot if isinstance(robot, RobotCard) else load_card(robot)


def _poses(solver: IMKSolver, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    poses = [solver.pose(qt) for qt in q]
    return np.array([p for p, _ in poses]), np.array([r for _, r in poses])


def retarget(
    source: Demonstration | HumanArmMotion | Body25Sequence,
    robot: str | Path | RobotCard,
    params: RetargetParams = RetargetParams(),
    progress: bool = False,
) -> RetargetResult:
    """q_target, q_JAM, q_IK and q_IMK (with poses, convergence and clearance) for every frame.

    q_IMK comes from the trajectory solver by default (one objective over the episode, inside the
    position and speed limits, out of the floor and of the robot itself); with ``solver="paper"``
    from Algorithm 1 frame by frame. Per frame, both chains warm-start from their own previous frame: the IK baseline from q_IK(t-1) (the first
    frame from the card's home pose); imitation kinematics runs Algorithm 1 from q_IMK(t-1), its
    inner IK solve first and then the outer loop, so that q_IMK stays continuous in time (the first
    frame from the joint target, free joints at home); with ``free_joint_inertia`` its zero-masked
    joints are also pulled toward q_IMK(t-1) in every inner solve.
    """
    motion = _motion(source)
    card = _card(robot)
    model = card.model
    targets = robot_targets(motion, card, params.match_axis_signs)
    slower = 1.0
    if params.retime:
        slower = min(
            retime_factor(
                targets.q_target,
                targets.mask,
                motion.fps,
                model.velocity_limit,
                model.lower,
                model.upper,
                params.retime_speed_fraction,
                card.acceleration_limit,
            ),
            params.max_retime_factor,
        )
        if slower > 1.0:
            motion = retime(motion, slower)
            targets = robot_targets(motion, card, params.match_axis_signs)
    solver = IMKSolver(model, params.imk, targets.tool_axis)
    collisions = collision_model(card)
    frames = motion.num_frames
    q_ik = np.zeros((frames, model.dof))
    q_imk = np.zeros((frames, model.dof))
    ik_error = np.zeros(frames)
    ik_iterations = np.zeros(frames, dtype=int)
    imk_iterations = np.zeros(frames, dtype=int)
    ik_ok = np.zeros(frames, dtype=bool)
    ik_reached = np.zeros(frames, dtype=bool)
    imk_ok = np.zeros(frames, dtype=bool)
    ik_seconds = imk_seconds = 0.0
    per_frame_imk = params.solver == "paper"
    q_prev_ik = card.home_q
    q_prev_imk = model.clip(np.where(targets.mask, targets.q_target[0], card.home_q))
    iterator = range(frames)
    if progress:
        from tqdm.auto import tqdm

        iterator = tqdm(iterator, desc=f"retarget {card.name}", unit="frame", leave=False)
    for t in iterator:
        target = pin.SE3(targets.rotations[t], targets.positions[t])
        start = time.perf_counter()
        q_ik[t], ik_error[t], ik_iterations[t], ik_ok[t], ik_reached[t] = solver.ik(target, q_prev_ik)
        middle = time.perf_counter()
        ik_seconds += middle - start
        q_prev_ik = q_ik[t]
        if per_frame_imk:
            anchor = solver.free_joint_anchor(q_prev_imk, targets.mask)
            q_start, _, _, start_ok, _ = solver.ik(target, q_prev_imk, anchor)
            q_imk[t], imk_iterations[t], imk_ok[t] = solver.imk(
                target, q_start, targets.q_target[t], targets.mask, anchor
            )
            imk_ok[t] &= start_ok
            imk_seconds += time.perf_counter() - middle
            q_prev_imk = q_imk[t]
    placement_scale, placement_offset = 1.0, None
    if not per_frame_imk:
        trajectory = TrajectoryIMK(model, params.trajectory, targets.tool_axis, collisions)
        solution = trajectory.solve(
            targets.positions,
            targets.rotations,
            targets.q_target,
            targets.mask,
            motion.fps,
            card.home_q,
            shoulder=targets.shoulder,
            reach=arm_length(model, card.K),
            floor=card_floor(card),
        )
        q_imk, imk_seconds = solution.q, solution.seconds
        imk_iterations[:] = solution.iterations
        imk_ok[:] = solution.converged
        placement_scale, placement_offset = solution.scale, solution.offset
    start = time.perf_counter()
    q_jam = model.clip(targets.q_target)
    jam_seconds = time.perf_counter() - start
    reconstructions = {}
    for name, q, unconverged, seconds in (
        ("ik", q_ik, ~ik_ok, ik_seconds),
        ("jam", q_jam, np.zeros(frames, dtype=bool), jam_seconds),
        ("imk", q_imk, ~imk_ok, imk_seconds),
    ):
        positions, rotations = _poses(solver, q)
        clearance = None if collisions is None else collisions.clearance(q)
        reconstructions[name] = Reconstruction(
            q,
            positions,
            rotations,
            unconverged,
            seconds,
            None if clearance is None else clearance.self_distance,
            None if clearance is None else clearance.floor_distance,
        )
    return RetargetResult(
        robot=card.name,
        joint_names=model.joint_names,
        fps=motion.fps,
        lower=model.lower.copy(),
        upper=model.upper.copy(),
        q_target=targets.q_target,
        mask=targets.mask,
        target_positions=targets.positions,
        target_rotations=targets.rotations,
        human_q=motion.q,
        human_joint_names=motion.joint_names,
        human_positions=motion.ee_position,
        scale=targets.scale,
        shoulder=targets.shoulder,
        signs=targets.signs,
        ik_iterations=ik_iterations,
        imk_iterations=imk_iterations,
        ik_error=ik_error,
        ik_reached=ik_reached,
        correspondence=tuple(targets.alignment.correspondence()),
        params=params.to_dict(),
        velocity_limit=model.velocity_limit.copy(),
        acceleration_limit=card.acceleration_limit,
        placement_scale=placement_scale,
        placement_offset=placement_offset,
        retime_factor=slower,
        **reconstructions,
    )
