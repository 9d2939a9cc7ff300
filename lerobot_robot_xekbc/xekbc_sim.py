"""``XekbcSim``: a robot card's arm in PyBullet behind LeRobot's ``Robot`` interface.

It reads and writes what the real robot does (for ``so101``: ``shoulder_pan.pos .. wrist_roll.pos``
in degrees from the calibrated middle, ``gripper.pos`` 0..100, as LeRobot's ``SOFollower``), so
``lerobot-replay`` and ``lerobot-rollout`` run a dataset or a policy on it unchanged. The arm is the
project's ``ArmSimulation`` (joint position control within the URDF limits); each ``send_action``
drives it toward the goal for one control period. A goal is capped with LeRobot's own
``ensure_safe_goal_position`` when ``max_relative_target`` is set, as ``SOFollower`` caps it, and
then passed through the card's ``CollisionGuard`` (unless ``collision_guard`` is off), which keeps
it inside the joint limits and out of the floor and of the robot itself. The gripper motor drives the
URDF joint of its name when there is one; otherwise its commanded value is kept and reported back.
"""

from __future__ import annotations

import logging
import math
import numbers
from functools import cached_property

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.robots.utils import ensure_safe_goal_position
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_robot_xekbc.action_log import ActionLog
from lerobot_robot_xekbc.config_xekbc_sim import XekbcSimConfig
from lerobot_robot_xekbc.errors import SimRobotError
from lerobot_robot_xekbc.motors import GripperRange, MotorMap
from lerobot_robot_xekbc.viewer import Viewer, check_display
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.kinematics.guard import CollisionGuard, card_guard
from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams, native_output_silenced

with native_output_silenced():
    import pybullet as p

logger = logging.getLogger(__name__)


class XekbcSim(Robot):
    """One robot card simulated headless in PyBullet, with the real robot's features and units."""

    config_class = XekbcSimConfig
    name = "xekbc_sim"

    def __init__(self, config: XekbcSimConfig) -> None:
        super().__init__(config)
        self.config = config
        self.card = load_card(config.card)
        self.motors = MotorMap(self.card)
        self.cameras: dict = {}
        self.sim: ArmSimulation | None = None
        self.viewer: Viewer | None = None
        self.gripper_index: int | None = None
        self.gripper: GripperRange | None = None
        self._gripper_value = self.motors.gripper_rest  # reported when the URDF has no gripper joint
        self._effort = self._speed = 0.0  # the gripper joint's force and speed limits
        self.goal: dict[str, float] = {}
        self.log: ActionLog | None = None
        self.guard: CollisionGuard | None = None

    # features ------------------------------------------------------------------------------------
    @cached_property
    def observation_features(self) -> dict[str, type]:
        """Every motor's position, ``float``, in LeRobot's order."""
        return dict.fromkeys(self.motors.names, float)

    @cached_property
    def action_features(self) -> dict[str, type]:
        """Every motor's goal position, ``float``, in LeRobot's order."""
        return dict.fromkeys(self.motors.names, float)

    # lifetime ------------------------------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        """Whether the PyBullet client is open."""
        return self.sim is not None

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        """Open the simulation with the arm at the card's home pose and the gripper at rest."""
        if self.config.gui:
            check_display()
        self.sim = ArmSimulation(self.card, SimParams(fps=self.config.fps, substeps=self.config.substeps))
        try:
            if self.config.collision_guard:
                self.guard = card_guard(self.card, self.config.collision_margin, self.config.fps)
            self.sim.place(self.card.home_q)
            self.configure()
            if self.config.gui:
                self.viewer = Viewer(self.sim)
        except Exception:
            self.sim.close()
            self.sim = None
            raise
        self.goal = self._present()
        self.log = ActionLog(
            card=self.card.name,
            names=list(self.motors.names),
            units=self.motors.units,
            fps=self.config.fps,
            gripper_simulated=self.gripper is not None,
            initial=dict(self.goal),
        )
        logger.info("%s connected (card %s).", self, self.card.name)

    @property
    def is_calibrated(self) -> bool:
        """Always: the simulated motors read the URDF's angles exactly."""
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate: the card's units count from its motors' zero, which is exact here."""

    def configure(self) -> None:
        """Give the gripper motor its URDF joint's position motor, at rest, when the URDF has the joint."""
        self.gripper_index, self.gripper = None, None
        joint = self.motors.gripper_joint
        if self.sim is None or joint is None:
            return
        for index in self.sim.locked_indices:
            info = p.getJointInfo(self.sim.body, index, physicsClientId=self.sim.client)
            if info[1].decode() == joint and info[2] == p.JOINT_REVOLUTE and info[9] > info[8]:
                self.gripper_index = index
                self.gripper = self.motors.gripper_range(float(info[8]), float(info[9]))
                self._effort = float(info[10]) if info[10] > 0 else 1e4
                self._speed = float(info[11]) if info[11] > 0 else 1e3
                rest = self.gripper.to_joint(self.motors.gripper_rest)
                p.resetJointState(self.sim.body, index, rest, 0.0, physicsClientId=self.sim.client)
                self._command_gripper(rest)
                return

    @check_if_not_connected
    def disconnect(self) -> None:
        """Write the action log (if ``log_path`` is set) and close the simulation."""
        try:
            if self.config.log_path is not None and self.log is not None:
                self.log.write(self.config.log_path)
        finally:
            if self.viewer is not None:
                self.viewer.close()
                self.viewer = None
            assert self.sim is not None
            self.sim.close()
            self.sim = None
        logger.info("%s disconnected.", self)

    # observation and action ----------------------------------------------------------------------
    def _present(self) -> dict[str, float]:
        assert self.sim is not None
        arm = self.motors.arm_values(self.sim.q())
        values = dict(zip(self.motors.arm_names, (float(v) for v in arm), strict=True))
        if self.motors.gripper_name is not None:
            if self.gripper is not None:
                angle = p.getJointState(self.sim.body, self.gripper_index, physicsClientId=self.sim.client)[0]
                values[self.motors.gripper_name] = self.gripper.to_value(angle)
            else:
                values[self.motors.gripper_name] = self._gripper_value
        return {name: values[name] for name in self.motors.names}

    @check_if_not_connected
    def get_observation(self) -> dict[str, float]:
        """Every motor's present position in LeRobot's units."""
        return self._present()

    def _goal(self, action: dict) -> dict[str, float]:
        unknown = [key for key in action if key not in self.action_features]
        if unknown:
            raise SimRobotError(
                f"{self.card.name}: the action names {unknown}, which are not motors of the card "
                f"(the robot's actions are {self.motors.names})"
            )
        goal = {}
        for key, value in action.items():
            number = float(value) if isinstance(value, numbers.Real) or hasattr(value, "item") else None
            if number is None or not math.isfinite(number):
                raise SimRobotError(
                    f"{self.card.name}: action '{key}' must be a finite number, not {value!r}"
                )
            goal[key] = number
        return goal

    def _capped(self, goal: dict[str, float], present: dict[str, float]) -> dict[str, float]:
        cap = self.config.max_relative_target
        if cap is None:
            return goal
        motors = {key: key.removesuffix(".pos") for key in goal}
        if isinstance(cap, dict):
            missing = [m for m in motors.values() if m not in cap]
            if missing:
                raise SimRobotError(
                    f"--robot.max_relative_target names no cap for the motors {missing} "
                    f"(it gives {sorted(cap)})"
                )
            cap = {motors[key]: cap[motors[key]] for key in goal}
        safe = ensure_safe_goal_position(
            {motors[key]: (value, present[key]) for key, value in goal.items()}, cap
        )
        return {key: float(safe[motors[key]]) for key in goal}

    @check_if_not_connected
    def send_action(self, action: dict) -> dict[str, float]:
        """Drive the arm toward ``action`` for one control period; returns the action sent (capped,
        then guarded).

        Motors the action leaves out keep their last goal, as a motor bus keeps its goal positions.
        A goal the policy's post-processor already guarded with the same card and margin
        (``xekbc_collision_guard``) passes this guard bit for bit.
        """
        assert self.sim is not None and self.log is not None
        requested = self._goal(action)
        present = self._present()
        sent = self._capped(requested, present)
        self.goal.update(sent)
        arm = np.array([self.goal[name] for name in self.motors.arm_names])
        chain = self.motors.chain_angles(arm)
        if self.guard is not None:
            guarded = self.guard(self.sim.q(), chain)
            if guarded.changed:
                chain = guarded.q
                values = self.motors.arm_values(chain).tolist()
                moved = {
                    n: v for n, v in zip(self.motors.arm_names, values, strict=True) if v != self.goal[n]
                }
                sent = {**sent, **moved}  # the goals sent, and any motor's kept goal the guard moved
                self.goal.update(moved)
        if self.motors.gripper_name is not None:
            value = self.motors.clip_gripper(self.goal[self.motors.gripper_name])
            if self.gripper is not None:
                self._command_gripper(self.gripper.to_joint(value))
            else:
                self._gripper_value = value
        self.sim.step(chain)
        if self.viewer is not None:
            self.viewer.show()
        self.log.add(requested, sent, self._present())
        return sent

    def _command_gripper(self, angle: float) -> None:
        assert self.sim is not None and self.gripper_index is not None
        p.setJointMotorControl2(
            self.sim.body,
            self.gripper_index,
            p.POSITION_CONTROL,
            targetPosition=angle,
            targetVelocity=0.0,
            force=self._effort,
            maxVelocity=self._speed,
            positionGain=self.sim.params.position_gain,
            velocityGain=self.sim.params.velocity_gain,
            physicsClientId=self.sim.client,
        )
