"""Imitation kinematics (paper §3.3.3, Algorithm 1) for one robot chain.

Inner loop: Levenberg-Marquardt IK on V_x (eq. 21, step eq. 23), each LM update preceded by a few
Adam steps on the same pose error. The first inner solve gives q_IK / x_IK. Outer loop: the pose
target moves toward the pose the joint-space target asks for, x_target <- x + eta_q dx with
dx = (I + lambda_q I)^-1 J dq and dq = q_target - q on the corresponding joints (eq. 24); the
zero-masked joints get no pull; they stay free variables of every inner LM solve, which is how
they compensate for the structural difference (the last paragraph of §3.3.3). The outer loop stops
when q moves less than ``tol_q`` in an iteration or after ``max_outer`` iterations: with ``eta_q``
and ``lambda_q`` these set how far q_IMK goes from q_IK toward q_target (the paper keeps a point of
consistency between pose and joint angles, not either target). Where the chain has more joints than
the weighted pose constrains (a 7-DoF arm, or the human model's two upper-arm rolls), the task-space
shift cannot move the redundant joint motion; with ``null_space_pull`` each outer iteration also
moves q by eta_q of dq projected on the Jacobian's null space. Every step is projected into the
joint limits. With ``free_joint_inertia`` the zero-masked joints are also pulled softly toward the
previous frame's q_IMK in every inner solve (a :class:`JointAnchor`), so that the motion the pose
leaves undetermined does not jump from frame to frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from lerobot_xekbc.kinematics.pose_weights import rotation_weights
from lerobot_xekbc.kinematics.robot_model import RobotModel


@dataclass(frozen=True)
class IMKParams:
    """Weights, step sizes, tolerances and caps of Algorithm 1 (defaults in docs/retargeting.md).

    Pose errors are weighted: position in metres times ``position_weight``; orientation (rotation
    vector, rad) times ``orientation_weight``, of which only ``roll_weight`` is kept for the
    rotation about the tool axis (5-DoF arms cannot match a full orientation).
    ``free_joint_inertia`` (per rad^2, against the squared weighted pose error) weights the pull of
    the zero-masked joints toward their previous-frame angles; 0 leaves them fully free (Algorithm 1).
    """

    position_weight: float = 1.0
    orientation_weight: float = 0.05
    roll_weight: float = 0.1
    lambda_x: float = 1e-4
    lambda_q: float = 0.0
    eta_x: float = 1.0
    eta_q: float = 0.1
    adam_steps: int = 2
    adam_lr: float = 0.005
    adam_above: float = 0.01
    tol_x: float = 1e-5
    tol_step: float = 1e-6
    tol_improvement: float = 1e-6
    tol_q: float = 1e-4
    max_inner: int = 50
    max_outer: int = 10
    max_backtracks: int = 4
    null_space_pull: bool = True
    free_joint_inertia: float = 0.0

    def __post_init__(self) -> None:
        """Refuse wrong types and out-of-range values by field name (a ``ParameterError``)."""
        from lerobot_xekbc.errors import ParameterError
        from lerobot_xekbc.validation import AT_LEAST_0, AT_LEAST_1, POSITIVE, check_fields

        # Weights, dampings and tolerances >= 0; step sizes > 0; every float finite.
        bounds = dict.fromkeys(
            (
                "position_weight",
                "orientation_weight",
                "roll_weight",
                "lambda_x",
                "lambda_q",
                "adam_above",
                "tol_x",
                "tol_step",
                "tol_improvement",
                "tol_q",
                "free_joint_inertia",
                "adam_steps",
                "max_outer",
                "max_backtracks",
            ),
            AT_LEAST_0,
        )
        bounds |= {"eta_x": POSITIVE, "eta_q": POSITIVE, "adam_lr": POSITIVE, "max_inner": AT_LEAST_1}
        check_fields(self, bounds)
        if self.position_weight == 0 and self.orientation_weight == 0:
            reason = (
                "position_weight and orientation_weight are both 0, which leaves no pose error to solve for"
            )
            raise ParameterError(f"IMKParams: {reason}", "position_weight", reason)


@dataclass
class FrameSolution:
    """The outputs of Algorithm 1 for one frame, with its convergence info."""

    q_ik: np.ndarray
    q_imk: np.ndarray
    ik_error: float  # weighted pose error norm at q_IK
    ik_iterations: int
    ik_converged: bool  # reached tol_x, or stationary (no step above tol_step) before max_inner
    ik_reached: bool  # reached tol_x
    imk_iterations: int
    imk_converged: bool  # outer loop met tol_q before max_outer


@dataclass(frozen=True)
class JointAnchor:
    """A soft pull of some joints toward given angles: the residual sqrt(weights) x (angles - q)
    joins the pose error of every inner solve."""

    angles: np.ndarray
    weights: np.ndarray  # (dof,) >= 0; joints with weight 0 are not pulled

    def residual(self, q: np.ndarray) -> np.ndarray:
        return np.sqrt(self.weights) * (self.angles - q)

    def jacobian(self) -> np.ndarray:
        """d(-residual)/dq, in the sign convention of the pose error's Jacobian."""
        return np.diag(np.sqrt(self.weights))


class IMKSolver:
    """Algorithm 1 on one :class:`RobotModel`; targets are poses in the chain's base frame."""

    def __init__(
        self,
        robot: RobotModel,
        params: IMKParams = IMKParams(),
        tool_axis: np.ndarray | None = None,
    ) -> None:
        self.robot = robot
        self.params = params
        self._model = robot.pinocchio_model
        self._data = self._model.createData()
        self._tip = robot.tip_frame_id
        pin.framesForwardKinematics(self._model, self._data, np.zeros(robot.dof))
        self._base = pin.SE3(self._data.oMf[robot.base_frame_id])
        self._lower = np.where(np.isfinite(robot.lower), robot.lower, -1e9)
        self._upper = np.where(np.isfinite(robot.upper), robot.upper, 1e9)
        self._tool_axis = (
            np.array([1.0, 0.0, 0.0])
            if tool_axis is None
            else np.asarray(tool_axis, float) / np.linalg.norm(tool_axis)
        )
        self._eye = np.eye(robot.dof)

    # pose error ----------------------------------------------------------------------------------
    def _weights(self, target_rotation: np.ndarray) -> np.ndarray:
        p = self.params
        W = np.zeros((6, 6))
        W[:3, :3] = p.position_weight * np.eye(3)
        W[3:, 3:] = rotation_weights(
            target_rotation[None], self._tool_axis, p.orientation_weight, p.roll_weight
        )[0]
        return W

    def _error_and_jacobian(
        self, q: np.ndarray, target: pin.SE3, W: np.ndarray, anchor: JointAnchor | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Weighted pose error and its Jacobian, followed by the anchor's residual when given."""
        J = pin.computeFrameJacobian(self._model, self._data, q, self._tip, pin.LOCAL_WORLD_ALIGNED)
        current = self._data.oMf[self._tip]
        error = np.empty(6)
        error[:3] = target.translation - current.translation
        error[3:] = pin.log3(target.rotation @ current.rotation.T)
        if anchor is None:
            return W @ error, W @ J.reshape(6, -1)
        return np.concatenate((W @ error, anchor.residual(q))), np.vstack(
            (W @ J.reshape(6, -1), anchor.jacobian())
        )

    def _project(self, q: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(q, self._lower), self._upper)

    # inner loop: Adam warm start + LM (Algorithm 1, lines 2-9) --------------------------------
    def solve_ik(
        self, q: np.ndarray, target: pin.SE3, anchor: JointAnchor | None = None
    ) -> tuple[np.ndarray, float, int, bool, bool]:
        """LM IK toward ``target`` (world frame). Returns (q, weighted pose error, iterations,
        converged, reached).

        Each LM update (eq. 23) is preceded by up to ``adam_steps`` Adam steps on the squared error
        while the weighted error is above ``adam_above`` (Adam moves every joint by about its
        learning rate, whatever the gradient, so near the solution it would only wander along weakly
        constrained directions); an Adam or LM step that does not lower the error is not taken (the
        LM step is halved up to ``max_backtracks`` times). Converged: the pose error is below
        ``tol_x``, or no step lowers the error (the target is out of reach and q is the closest pose
        the limits allow). With an ``anchor`` its residual joins the error that is minimised, while
        the returned error and the tests are on the pose alone.
        """
        p = self.params
        W = self._weights(target.rotation)
        m = np.zeros(self.robot.dof)
        v = np.zeros(self.robot.dof)
        adam_t = 0
        error, J = self._error_and_jacobian(q, target, W, anchor)
        cost = float(error @ error)
        damping = p.lambda_x

        def pose_cost(residual: np.ndarray) -> float:
            return float(residual[:6] @ residual[:6])

        for iteration in range(1, p.max_inner + 1):
            if pose_cost(error) < p.tol_x**2:
                return q, math.sqrt(pose_cost(error)), iteration - 1, True, True
            for _ in range(p.adam_steps if pose_cost(error) > p.adam_above**2 else 0):
                gradient = -(J.T @ error)
                adam_t += 1
                m = 0.9 * m + 0.1 * gradient
                v = 0.999 * v + 0.001 * gradient * gradient
                m_hat = m / (1 - 0.9**adam_t)
                v_hat = v / (1 - 0.999**adam_t)
                trial = self._project(q - p.adam_lr * m_hat / (np.sqrt(v_hat) + 1e-8))
                trial_error, trial_J = self._error_and_jacobian(trial, target, W, anchor)
                trial_cost = float(trial_error @ trial_error)
                if trial_cost >= cost:
                    break
                q, error, J, cost = trial, trial_error, trial_J, trial_cost
            improved = False
            JtJ, Jte = J.T @ J, J.T @ error
            for _ in range(p.max_backtracks + 1):
                step = self._step(q, JtJ, Jte, damping, anchor is not None)
                trial = self._project(q + p.eta_x * step)
                trial_error, trial_J = self._error_and_jacobian(trial, target, W, anchor)
                trial_cost = float(trial_error @ trial_error)
                if trial_cost < cost:
                    improved = True
                    damping = max(damping * 0.3, 1e-12)
                    break
                damping *= 10.0
            if not improved:
                return q, math.sqrt(pose_cost(error)), iteration, True, pose_cost(error) < p.tol_x**2
            moved = float(np.linalg.norm(trial - q))
            gain = cost - trial_cost
            q, error, J, cost = trial, trial_error, trial_J, trial_cost
            if moved < p.tol_step or gain < p.tol_improvement * cost:
                return q, math.sqrt(pose_cost(error)), iteration, True, pose_cost(error) < p.tol_x**2
        reached = pose_cost(error) < p.tol_x**2
        return q, math.sqrt(pose_cost(error)), p.max_inner, reached, reached

    def _step(
        self, q: np.ndarray, JtJ: np.ndarray, Jte: np.ndarray, damping: float, hold_at_limits: bool
    ) -> np.ndarray:
        """The LM step (eq. 23). With ``hold_at_limits`` the joints that sit on a limit and would
        step past it are held there (an active set) and the others take the whole step: under an
        anchor's small pull a clipped step only creeps along the limit until ``max_inner``."""
        step = np.linalg.solve(JtJ + damping * self._eye, Jte)
        held = ((q <= self._lower + 1e-9) & (step < 0)) | ((q >= self._upper - 1e-9) & (step > 0))
        if not hold_at_limits or not held.any():
            return step
        free = ~held
        step = np.zeros_like(step)
        step[free] = np.linalg.solve(JtJ[np.ix_(free, free)] + damping * np.eye(int(free.sum())), Jte[free])
        return step

    # outer loop (Algorithm 1, lines 1, 10-16) -----------------------------------------------------
    def ik(
        self, target_base: pin.SE3, q_init: np.ndarray, anchor: JointAnchor | None = None
    ) -> tuple[np.ndarray, float, int, bool, bool]:
        """The first inner solve: q_IK toward the pose target (base frame) from a warm start."""
        return self.solve_ik(self._project(np.array(q_init, float)), self._base * target_base, anchor)

    def free_joint_anchor(self, q_previous: np.ndarray, mask: np.ndarray) -> JointAnchor | None:
        """The pull of the zero-masked joints toward the previous frame's q_IMK (``free_joint_inertia``).

        Those joints are free variables of the inner solves (§3.3.3); where the pose leaves some of
        their motion undetermined (a target out of reach, two joint axes aligned at a wrist
        singularity), the solve would settle them anywhere along it and q_IMK would jump from frame
        to frame. The pull keeps them where they were unless the pose needs them elsewhere. None
        when the inertia is 0 or every joint is masked."""
        weights = np.where(np.asarray(mask, bool), 0.0, self.params.free_joint_inertia)
        if not (weights > 0).any():
            return None
        return JointAnchor(np.array(q_previous, float), weights)

    def imk(
        self,
        target_base: pin.SE3,
        q_ik: np.ndarray,
        q_target: np.ndarray,
        mask: np.ndarray,
        anchor: JointAnchor | None = None,
    ) -> tuple[np.ndarray, int, bool]:
        """The outer loop from q_IK toward the joint target; returns (q_IMK, outer iterations, converged).

        Converged means every inner solve ended by its own tests (pose reached or no further
        improvement) rather than by ``max_inner``; the outer loop ends at ``tol_q`` or ``max_outer``.
        """
        p = self.params
        mask = np.asarray(mask, dtype=bool)
        q = np.array(q_ik, float)
        q_goal = np.where(mask, q_target, 0.0)
        converged, outer = True, 0
        for outer in range(1, (p.max_outer if mask.any() else 0) + 1):  # noqa: B007 (the count is returned)
            J = pin.computeFrameJacobian(
                self._model, self._data, q, self._tip, pin.LOCAL_WORLD_ALIGNED
            ).reshape(6, -1)
            current = pin.SE3(self._data.oMf[self._tip])
            dq = np.where(mask, q_goal - q, 0.0)
            dx = J @ dq / (1.0 + p.lambda_q)
            shifted = pin.SE3(
                pin.exp3(p.eta_q * dx[3:]) @ current.rotation, current.translation + p.eta_q * dx[:3]
            )
            q_next, _, _, inner_ok, _ = self.solve_ik(q, shifted, anchor)
            converged &= inner_ok
            if p.null_space_pull:
                q_next = self._null_space_step(q_next, np.where(mask, q_goal - q_next, 0.0), shifted)
            change = float(np.linalg.norm(q_next - q))
            q = q_next
            if change < p.tol_q:
                break
        return q, outer, converged

    def _null_space_step(self, q: np.ndarray, dq: np.ndarray, target: pin.SE3) -> np.ndarray:
        """q moved by eta_q of dq projected on the null space of the weighted pose Jacobian: joint
        motion toward the target that leaves the (weighted) pose unchanged to first order."""
        _, J = self._error_and_jacobian(q, target, self._weights(target.rotation))
        projector = self._eye - np.linalg.pinv(J, rcond=1e-6) @ J
        return self._project(q + self.params.eta_q * projector @ dq)

    def solve(
        self, target_base: pin.SE3, q_target: np.ndarray, mask: np.ndarray, q_init: np.ndarray
    ) -> FrameSolution:
        """q_IK and q_IMK for one frame: pose target in the base frame, joint target with its mask,
        and the warm start (usually the previous frame's q_IK)."""
        q_ik, error, iterations, converged, reached = self.ik(target_base, q_init)
        q_imk, outer, imk_converged = self.imk(target_base, q_ik, q_target, mask)
        return FrameSolution(q_ik, q_imk, error, iterations, converged, reached, outer, imk_converged)

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position and rotation in the base frame."""
        pin.framesForwardKinematics(self._model, self._data, q)
        tip = self._base.actInv(self._data.oMf[self._tip])
        return tip.translation.copy(), tip.rotation.copy()
