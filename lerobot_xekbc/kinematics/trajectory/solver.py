"""Trajectory imitation kinematics: the paper's two targets solved for a whole episode at once.

One least-squares objective over every frame's joints: the placed pose target (eq. 21), the joint
target of the joint matrix on the corresponding joints (eq. 22, zero-masked joints free), joint
velocity and acceleration (one motion, not T separate answers), stiff penalties at the position and
speed limits and at the collision margins, and a prior on the placement of the target path (a
uniform scale about its centre and a rigid offset, free so that a path the robot cannot draw where
the scaling put it is drawn where it can, and smaller where it cannot keep its shape at full
size). Levenberg-Marquardt on the block-banded normal equations; a last projection makes the
limits exact.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from lerobot_xekbc.errors import ParameterError
from lerobot_xekbc.kinematics.collision import CollisionModel
from lerobot_xekbc.kinematics.pose_weights import rotation_weights
from lerobot_xekbc.kinematics.robot_model import RobotModel
from lerobot_xekbc.kinematics.shape import similarity_shape_error
from lerobot_xekbc.kinematics.trajectory.costs import (
    CollisionCost,
    ConfigurationLimit,
    JointTargetCost,
    PlacementPrior,
    PoseCost,
    PostureCost,
    SmoothnessCost,
    VelocityLimit,
)
from lerobot_xekbc.kinematics.trajectory.normal_equations import NormalEquations
from lerobot_xekbc.kinematics.trajectory.state import ChainKinematics, Placement, TrajectoryState
from lerobot_xekbc.validation import AT_LEAST_0, AT_LEAST_1, POSITIVE, Bound, check_fields


@dataclass(frozen=True)
class TrajectoryIMKParams:
    """Weights of the trajectory objective (squared residuals; docs/retargeting.md says why).

    Pose: position per metre and orientation per radian, only ``roll_weight`` of the rotation
    about the tool axis kept, as in Algorithm 1. ``joint_weight`` (per rad^2) is the paper's
    trade-off between the pose and joint targets. Velocity and acceleration weights are per
    (rad/s)^2 and (rad/s^2)^2. ``free_placement`` lets the solve scale and move the target path;
    ``shrink_scales`` are the sizes tried for a moved path drawn past ``shape_tolerance``, each
    centred ``shrunk_centre_reach`` of the reach out from the shoulder, and ``min_placement_scale``
    the smallest size the path is ever drawn at."""

    position_weight: float = 1.0
    orientation_weight: float = 0.05
    roll_weight: float = 0.1
    joint_weight: float = 0.01
    joint_weight_doublings: int = 1
    shape_tolerance: float = 0.10
    posture_weight: float = 1e-4
    velocity_weight: float = 1e-6
    acceleration_weight: float = 1e-8
    limit_weight: float = 1e3
    limit_margin: float = 1e-3
    velocity_fraction: float = 0.97
    free_placement: bool = True
    shrink_scales: tuple[float, ...] = (0.7, 0.5, 0.35)
    shrunk_centre_reach: float = 0.6
    min_placement_scale: float = 0.3
    offset_weight: float = 1.0
    scale_weight: float = 1.0
    reach_ratio: float = 0.85
    reach_tolerance: float = 0.01
    unreached_fraction: float = 0.02
    floor_clearance: float = 0.02
    max_iterations: int = 200
    collision_margin: float = 0.01
    collision_weight: float = 1e5
    collision_rounds: int = 4
    feasible_iterates: bool = True  # every trial trajectory projected into the limits before it is scored
    tolerance: float = 1e-7
    step_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        """Refuse wrong types and out-of-range values by field name (a ``ParameterError``)."""
        bounds = {item.name: AT_LEAST_0 for item in dataclasses.fields(self)}
        bounds |= {
            "max_iterations": AT_LEAST_1,
            "velocity_fraction": UNIT_INTERVAL,
            "reach_ratio": UNIT_INTERVAL,
            "shape_tolerance": POSITIVE,
            "position_weight": POSITIVE,
            "min_placement_scale": UNIT_INTERVAL,
            "shrunk_centre_reach": UNIT_INTERVAL,
        }
        check_fields(self, bounds)
        for value in self.shrink_scales:
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 < value < 1.0:
                raise ParameterError(
                    f"TrajectoryIMKParams.shrink_scales = {self.shrink_scales!r}: every size must lie "
                    "strictly between 0 and 1",
                    "shrink_scales",
                    "a size outside (0, 1)",
                )


UNIT_INTERVAL = Bound(above=0, maximum=1)


@dataclass(frozen=True)
class TrajectorySolution:
    """q_IMK for the episode and how it was reached."""

    q: np.ndarray  # (T, n)
    scale: float  # placement of the target path: uniform scale about its centre
    offset: np.ndarray  # (3,) and rigid offset, robot base frame (m)
    iterations: int
    converged: bool  # before max_iterations, the cost stopped decreasing or no joint moved step_tolerance
    cost: float
    projection: float  # largest joint change (rad) made by the final projection into the limits
    seconds: float
    collision_frames: int = 0  # frames that needed the collision terms (closer than the margin)
    joint_weight: float = 0.0  # the joint weight the trade-off settled on
    shape_error: float = 0.0  # similarity-invariant shape error of the drawn path to the target path
    touching_frames: int | None = None  # frames in contact (floor, itself); counted when sizes are compared
    sizes_tried: tuple[float, ...] = (1.0,)  # the sizes of the target path solved, the chosen one first


def project_into_limits(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_step: np.ndarray
) -> np.ndarray:
    """The nearest-in-time feasible trajectory: each frame clipped into the position limits and
    within ``max_step`` of the previous (always possible, since the previous frame is inside).

    Frames are walked one by one only where a step breaks the limit, from there until a frame
    passes unchanged; the frames after it are checked at once."""
    out = np.clip(q, lower, upper)
    t = 1
    while t < len(out):
        over = np.flatnonzero((np.abs(np.diff(out[t - 1 :], axis=0)) > max_step).any(axis=1))
        if len(over) == 0:
            break
        t += int(over[0])
        while t < len(out):
            previous, current = out[t - 1], out[t]
            step = np.minimum(
                np.maximum(current, np.maximum(previous - max_step, lower)),
                np.minimum(previous + max_step, upper),
            )
            unchanged = bool((step == current).all())
            out[t] = step
            t += 1
            if unchanged:
                break
    return out


def storable_step(max_step: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``max_step`` less what rounding to float32 can add to a step of ``q`` (T, dof) in any linear
    units (a dataset's degrees, a motor's -100..100 range): a motion at its speed limit stays within
    it once stored."""
    span = np.where(np.isfinite(upper - lower) & (upper - lower < 1e3), upper - lower, 0.0)
    scale = np.abs(q).max(axis=0) + span
    return np.maximum(max_step - 4.0 * float(np.finfo(np.float32).eps) * scale, 0.0)


def reachable_offset(
    positions: np.ndarray,
    shoulder: np.ndarray,
    reach: float,
    ratio: float,
    floor: float | None,
    clearance: float,
) -> np.ndarray:
    """The shortest shift of a path (base frame) that puts every point within ``ratio`` of the arm's
    reach from its shoulder (along the line from the path's centre to the shoulder, never past it)
    and, with a floor, ``clearance`` above it."""
    offset = np.zeros(3)
    centre = positions.mean(axis=0)
    limit = ratio * reach
    for _ in range(60):
        distances = np.linalg.norm(positions + offset - shoulder, axis=1)
        excess = float(distances.max() - limit)
        inward = shoulder - (centre + offset)
        if excess <= 1e-4 or np.linalg.norm(inward) < 1e-9:
            break
        # never past the shoulder: a path too large to fit anywhere stops centred on it
        offset = offset + min(excess, float(np.linalg.norm(inward))) * inward / np.linalg.norm(inward)
    if floor is not None:
        lowest = float((positions + offset)[:, 2].min())
        offset[2] += max(floor + clearance - lowest, 0.0)
    return offset


def tracking_start(
    kinematics: ChainKinematics,
    pose: PoseCost,
    joints: JointTargetCost,
    posture: PostureCost,
    lower: np.ndarray,
    upper: np.ndarray,
    max_step: np.ndarray,
    damping: float = 1e-4,
    first_iterations: int = 60,
    steps_per_frame: int = 3,
    tolerance: float = 1e-6,
) -> np.ndarray:
    """A feasible first guess: the per-frame objective (pose, joint target, posture) minimised by
    damped Gauss-Newton steps, many on the first frame, then a few per frame from the previous
    frame's answer, each frame kept inside the limits and within ``max_step`` of the previous."""
    model, data, tip, placements = kinematics.model, kinematics.data, kinematics.tip, kinematics.data.oMf
    jacobian, world, log3, solve = (
        pin.computeFrameJacobian,
        pin.LOCAL_WORLD_ALIGNED,
        pin.log3,
        np.linalg.solve,
    )
    frames, dof = joints.q_target.shape
    out = np.empty((frames, dof))
    regularisation = joints.weights + posture.weights
    damped = np.diag(regularisation) + damping * np.eye(dof)
    goals = joints.weights * joints.q_target + posture.weights * posture.rest
    q = np.clip(np.where(joints.weights > 0, joints.q_target[0], posture.rest), lower, upper)
    weighted_jacobian, weighted_error = np.empty((6, dof)), np.empty(6)
    position_weight, tolerance_squared = pose.position_weight, tolerance**2
    for t in range(frames):
        rotation_weight, target_position, target_rotation = (
            pose.rotation_weights[t],
            pose.positions[t],
            pose.rotations[t],
        )
        low, high = (
            (lower, upper)
            if t == 0
            else (np.maximum(out[t - 1] - max_step, lower), np.minimum(out[t - 1] + max_step, upper))
        )
        for _ in range(first_iterations if t == 0 else steps_per_frame):
            J = jacobian(model, data, q, tip, world)
            current = placements[tip].homogeneous
            # W = diag(position_weight I, rotation_weight): weighted Jacobian and pose error
            weighted_jacobian[:3] = position_weight * J[:3]
            weighted_jacobian[3:] = rotation_weight @ J[3:]
            weighted_error[:3] = position_weight * (target_position - current[:3, 3])
            weighted_error[3:] = rotation_weight @ log3(target_rotation @ current[:3, :3].T)
            rhs = weighted_jacobian.T @ weighted_error + goals[t] - regularisation * q
            if rhs @ rhs < tolerance_squared:
                break
            q = np.minimum(
                np.maximum(q + solve(weighted_jacobian.T @ weighted_jacobian + damped, rhs), low), high
            )
        out[t] = q
    return out


def comfortable_shift(centre: np.ndarray, shoulder: np.ndarray, reach: float, fraction: float) -> np.ndarray:
    """The shift (base frame) that centres a shrunk path ``fraction`` of the reach out from the
    shoulder at its height, horizontally toward where the path lay (ahead, +x, if right above it):
    out in front of the arm rather than around its own base column, where a small path folds it."""
    away = np.asarray(centre, float) - shoulder
    away[2] = 0.0
    length = float(np.linalg.norm(away))
    direction = away / length if length > 1e-6 else np.array([1.0, 0.0, 0.0])
    return shoulder + fraction * reach * direction - centre


def choose_size(candidates: list[TrajectorySolution], tolerance: float) -> TrajectorySolution:
    """The first (largest) candidate drawn out of contact within ``tolerance`` of the target's shape;
    else the candidate out of contact with the best shape; else the one touching on fewest frames."""
    free = [c for c in candidates if c.touching_frames == 0]
    within = [c for c in free if c.shape_error <= tolerance]
    if within:
        return within[0]
    if free:
        return min(free, key=lambda c: c.shape_error)
    return min(candidates, key=lambda c: (c.touching_frames, c.shape_error))


class TrajectoryIMK:
    """Solves one robot's episode; targets are given in the chain's base frame. With a
    :class:`CollisionModel`, frames that come closer than the margin to the floor or to the robot
    itself get collision terms and the episode is solved again (an active set, a few rounds)."""

    def __init__(
        self,
        robot: RobotModel,
        params: TrajectoryIMKParams = TrajectoryIMKParams(),
        tool_axis: np.ndarray | None = None,
        collision: CollisionModel | None = None,
    ) -> None:
        self.robot = robot
        self.collision = collision
        self.params = params
        self.kinematics = ChainKinematics(robot.pinocchio_model, robot.tip_frame_id)
        data = robot.pinocchio_model.createData()
        pin.framesForwardKinematics(robot.pinocchio_model, data, np.zeros(robot.dof))
        self.base = pin.SE3(data.oMf[robot.base_frame_id])
        self.tool_axis = (
            np.array([1.0, 0.0, 0.0])
            if tool_axis is None
            else np.asarray(tool_axis, float) / np.linalg.norm(tool_axis)
        )
        self.lower = np.where(np.isfinite(robot.lower), robot.lower, -1e3)
        self.upper = np.where(np.isfinite(robot.upper), robot.upper, 1e3)

    def costs(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        q_target: np.ndarray,
        mask: np.ndarray,
        rest: np.ndarray,
        dt: float,
        reference_offset: np.ndarray | None = None,
        params: TrajectoryIMKParams | None = None,
    ) -> list:
        """The objective's terms for world-frame targets (with ``params``, or the solver's own)."""
        p = self.params if params is None else params
        mask = np.asarray(mask, bool)
        terms: list = [
            PoseCost(
                positions,
                rotations,
                p.position_weight,
                rotation_weights(rotations, self.tool_axis, p.orientation_weight, p.roll_weight),
            ),
            JointTargetCost(np.clip(q_target, self.lower, self.upper), np.where(mask, p.joint_weight, 0.0)),
            PostureCost(rest, np.where(mask, 0.0, p.posture_weight)),
            SmoothnessCost(1, p.velocity_weight, dt),
            SmoothnessCost(2, p.acceleration_weight, dt),
            ConfigurationLimit(self.lower, self.upper, p.limit_weight, p.limit_margin),
            VelocityLimit(self.robot.velocity_limit, dt, p.limit_weight, p.velocity_fraction),
        ]
        if p.free_placement:
            radius = float(np.sqrt(((positions - positions.mean(axis=0)) ** 2).sum(axis=1).mean()))
            reference = np.zeros(3) if reference_offset is None else reference_offset
            terms.append(PlacementPrior(p.offset_weight, p.scale_weight, len(positions), radius, reference))
        return terms

    def solve(
        self,
        target_positions: np.ndarray,
        target_rotations: np.ndarray,
        q_target: np.ndarray,
        mask: np.ndarray,
        fps: float,
        rest: np.ndarray,
        shoulder: np.ndarray | None = None,
        reach: float | None = None,
        floor: float | None = None,
        q_init: np.ndarray | None = None,
    ) -> TrajectorySolution:
        """q_IMK (T, n) for base-frame pose targets, the joint target with its mask, the episode's
        frame rate and a rest posture for the free joints. With ``free_placement``, the robot's
        shoulder and reach (base frame) and the floor height place the path where the arm can draw
        it before the solve refines the placement. Starts from ``q_init`` or a tracking pass."""
        # The banded factorisations are small: BLAS threads only contend with each other on them.
        with threadpool_limits(limits=1, user_api="blas"):
            return self._solve(
                target_positions, target_rotations, q_target, mask, fps, rest, shoulder, reach, floor, q_init
            )

    def _solve(
        self, target_positions, target_rotations, q_target, mask, fps, rest, shoulder, reach, floor, q_init
    ) -> TrajectorySolution:  # noqa: ANN001
        """The solve at the size the scaling gave the path; where the path had to be moved and the
        drawing misses its shape, the same solve on the path shrunk to each of ``shrink_scales`` and
        centred out in front of the shoulder (its position weight raised by 1/size^2, so that the
        balance with the joint target does not change with the size); :func:`choose_size` picks."""
        start = time.perf_counter()
        p = self.params
        args = (target_rotations, q_target, mask, fps, rest, shoulder, reach, floor, q_init)
        first, moved = self._solve_placed(p, np.asarray(target_positions, float), 1.0, *args)
        if not moved or first.shape_error <= p.shape_tolerance or not p.shrink_scales:
            return dataclasses.replace(first, seconds=time.perf_counter() - start)
        positions = np.asarray(target_positions, float)
        centre = positions.mean(axis=0)
        candidates = [self._with_contacts(first)]
        shift = np.zeros(3)
        if shoulder is not None and reach is not None:
            shift = comfortable_shift(centre, np.asarray(shoulder, float), reach, p.shrunk_centre_reach)
        for size in sorted(p.shrink_scales, reverse=True):
            weighted = dataclasses.replace(p, position_weight=p.position_weight / size**2)
            solution, _ = self._solve_placed(
                weighted, centre + shift + size * (positions - centre), size, *args
            )
            solution = self._with_contacts(dataclasses.replace(solution, offset=solution.offset + shift))
            candidates.append(solution)
            if solution.touching_frames == 0 and solution.shape_error <= p.shape_tolerance:
                break
        chosen = choose_size(candidates, p.shape_tolerance)
        tried = (chosen.sizes_tried[0],) + tuple(c.sizes_tried[0] for c in candidates if c is not chosen)
        return dataclasses.replace(
            chosen,
            iterations=sum(c.iterations for c in candidates),
            seconds=time.perf_counter() - start,
            sizes_tried=tried,
        )

    def _with_contacts(self, solution: TrajectorySolution) -> TrajectorySolution:
        """The solution with its frames in contact counted (only sizes being compared need them)."""
        checked = self.collision is not None and self.collision.num_pairs
        touching = sum(self.collision.near(q, 0.0) for q in solution.q) if checked else 0
        return dataclasses.replace(solution, touching_frames=int(touching))

    def _solve_placed(
        self,
        p: TrajectoryIMKParams,
        target_positions: np.ndarray,
        size: float,
        target_rotations,  # noqa: ANN001
        q_target,  # noqa: ANN001
        mask,  # noqa: ANN001
        fps,  # noqa: ANN001
        rest,  # noqa: ANN001
        shoulder,  # noqa: ANN001
        reach,  # noqa: ANN001
        floor,  # noqa: ANN001
        q_init,  # noqa: ANN001
    ) -> tuple[TrajectorySolution, bool]:
        """One solve of the episode with the path at ``size`` (already applied to the targets), and
        whether the reach rule had to move it."""
        moved = False
        mask = np.asarray(mask, bool)
        R, t = self.base.rotation, self.base.translation
        positions = np.asarray(target_positions, float) @ R.T + t
        rotations = R @ np.asarray(target_rotations, float)
        dt = 1.0 / float(fps)
        offset = np.zeros(3)
        terms = self.costs(
            positions, rotations, np.asarray(q_target, float), mask, np.asarray(rest, float), dt, offset, p
        )
        max_step = self.robot.velocity_limit * dt
        if q_init is None:
            q_init = tracking_start(
                self.kinematics,
                terms[0],
                terms[1],
                terms[2],
                self.lower,
                self.upper,
                max_step * p.velocity_fraction,
            )
            if p.free_placement and shoulder is not None and reach is not None:
                missed = (
                    np.linalg.norm(self.kinematics.evaluate(q_init)[0] - positions, axis=1)
                    > p.reach_tolerance
                )
                below = (
                    floor is not None
                    and float(np.asarray(target_positions)[:, 2].min()) < floor + p.floor_clearance
                )
                if missed.mean() > p.unreached_fraction or below:
                    # The path leaves the arm's reach (or enters the floor) where the scaling put it: move it.
                    moved = True
                    offset = R @ reachable_offset(
                        np.asarray(target_positions, float),
                        np.asarray(shoulder, float),
                        reach,
                        p.reach_ratio,
                        floor,
                        p.floor_clearance,
                    )
                    terms = self.costs(
                        positions,
                        rotations,
                        np.asarray(q_target, float),
                        mask,
                        np.asarray(rest, float),
                        dt,
                        offset,
                        p,
                    )
                    placed = dataclasses.replace(terms[0], positions=positions + offset)
                    q_init = tracking_start(
                        self.kinematics,
                        placed,
                        terms[1],
                        terms[2],
                        self.lower,
                        self.upper,
                        max_step * p.velocity_fraction,
                    )
        q = np.clip(np.asarray(q_init, float), self.lower, self.upper)
        state = TrajectoryState.at(
            self.kinematics,
            q,
            Placement(
                positions.mean(axis=0),
                offset=offset,
                free=p.free_placement,
                min_scale=p.min_placement_scale / size,
            ),
        )
        feasible = max_step if p.feasible_iterates else None
        state, cost, iterations, converged = self._minimise(terms, state, feasible)
        joint_weight = p.joint_weight
        for _ in range(p.joint_weight_doublings):
            # The paper's trade-off, by a stated criterion: the heaviest joint weight (doubling) at
            # which the drawn path keeps the target's shape within shape_tolerance.
            heavier = dataclasses.replace(terms[1], weights=2.0 * terms[1].weights)
            trial_terms = [heavier if term is terms[1] else term for term in terms]
            trial, trial_cost, more, trial_converged = self._minimise(trial_terms, state, feasible)
            iterations += more
            drawn = self.kinematics.evaluate(project_into_limits(trial.q, self.lower, self.upper, max_step))[
                0
            ]
            if similarity_shape_error(drawn, positions) > p.shape_tolerance:
                break
            terms, state, cost, converged, joint_weight = (
                trial_terms,
                trial,
                trial_cost,
                trial_converged,
                2.0 * joint_weight,
            )
        final = self._stored(state.q, max_step)
        guarded = np.zeros(len(final), dtype=bool)
        for _ in range(p.collision_rounds if self.collision is not None and self.collision.num_pairs else 0):
            close = np.array([self.collision.near(q, p.collision_margin) for q in final])
            touching = np.array([self.collision.near(q, 0.0) for q in final[close]], dtype=bool)
            if not (close & ~guarded).any() and not touching.any():
                break
            guarded |= np.convolve(close, np.ones(5), mode="same") > 0  # the frames and two either side
            frames_guarded = np.flatnonzero(guarded)
            nearest = np.array([self.collision.distances(final[t]) for t in frames_guarded]).min(axis=0)
            pairs = np.flatnonzero(nearest < 3.0 * p.collision_margin).tolist()
            terms = [term for term in terms if not isinstance(term, CollisionCost)]
            terms.append(
                CollisionCost(
                    self.collision.restricted(pairs), p.collision_weight, p.collision_margin, frames_guarded
                )
            )
            state, cost, more, converged = self._minimise(terms, state, feasible)
            iterations += more
            final = self._stored(state.q, max_step)
        solution = TrajectorySolution(
            q=final,
            scale=size * float(state.placement.scale),
            offset=R.T @ state.placement.offset,
            iterations=iterations,
            converged=converged,
            cost=cost,
            projection=float(np.abs(final - state.q).max()),
            seconds=0.0,
            collision_frames=int(guarded.sum()),
            joint_weight=joint_weight,
            shape_error=similarity_shape_error(self.kinematics.evaluate(final)[0], positions),
            sizes_tried=(size,),
        )
        return solution, moved

    def _stored(self, q: np.ndarray, max_step: np.ndarray) -> np.ndarray:
        """The final motion: ``q`` projected into the position limits and the speed limits as a
        dataset stores them (:func:`storable_step`)."""
        return project_into_limits(
            q, self.lower, self.upper, storable_step(max_step, q, self.lower, self.upper)
        )

    def _minimise(
        self, terms: list, state: TrajectoryState, max_step: np.ndarray | None = None
    ) -> tuple[TrajectoryState, float, int, bool]:
        """Levenberg-Marquardt on the banded normal equations: (state, cost, iterations, converged).
        With ``max_step`` every trial is projected into the position limits and that per-frame step
        before it is scored, so the collision terms never act on a trajectory the limits would move."""
        p = self.params
        cost = total_cost(terms, state)
        damping, converged, iteration = 1e-3, False, 0
        frames, dof = state.q.shape
        for iteration in range(1, p.max_iterations + 1):
            equations = NormalEquations(frames, dof, state.placement.size)
            for term in terms:
                term.add_to(equations, state)
            improved = False
            while damping < 1e10:
                dq, dp = equations.solve(damping)
                stepped = (
                    state.q + dq
                    if max_step is None
                    else project_into_limits(state.q + dq, self.lower, self.upper, max_step)
                )
                trial = TrajectoryState.at(self.kinematics, stepped, state.placement.stepped(dp))
                trial_cost = total_cost(terms, trial)
                if trial_cost < cost:
                    improved = True
                    break
                damping *= 10.0
            if not improved:
                return state, cost, iteration, True
            gain = (cost - trial_cost) / max(cost, 1e-300)
            moved = float(np.abs(trial.q - state.q).max())
            state, cost = trial, trial_cost
            damping = max(damping * 0.2, 1e-9)
            if gain < p.tolerance or moved < p.step_tolerance:
                return state, cost, iteration, True
        return state, cost, iteration, converged


def total_cost(terms: list, state: TrajectoryState) -> float:
    """1/2 the sum of every term's squared residuals."""
    return 0.5 * sum(float(np.sum(term.residuals(state) ** 2)) for term in terms)
