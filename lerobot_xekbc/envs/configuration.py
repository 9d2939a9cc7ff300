"""The LeRobot ``EnvConfig`` ``xekbc_pybullet``: ``lerobot-eval --env.type=xekbc_pybullet --env.robot=NAME``.

Everything the env knows comes from its fields. The reference episode comes from ``--env.dataset_root``
or, when it is not given, from the dataset the checkpoint named by ``--env.policy_path`` was trained
on; with ``--env.policy_path`` a checkpoint trained for another robot is refused before any env is
built, and a checkpoint that takes ``observation.environment_state`` is fed it. A checkpoint trained on
a cross-embodiment dataset drives any robot of its set through the env processors
(``envs.shared_joints``), with that robot's own dataset as ``--env.dataset_root``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_xekbc.envs import GYM_ID
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M


@EnvConfig.register_subclass("xekbc_pybullet")
@dataclass
class XekbcPyBulletEnvConfig(EnvConfig):
    """One robot card simulated in PyBullet, tracking an episode of its dataset.

    Args:
        task: The task name LeRobot reports; the env has one task, tracking the reference episode.
        robot: The robot card (bundled name or path to a ``.toml`` card) to simulate.
        dataset_root: The LeRobotDataset of that robot holding the reference episode; when None, the
            training dataset of the checkpoint at ``policy_path``.
        episode_index: The episode of the dataset to track.
        substeps: Physics steps per control step.
        position_gain: The PyBullet position controller's gain.
        success_tolerance_m: The reward's length scale (m): exp(-e / tolerance) per step. An episode
            succeeds when the rollout follows the reference (``sim.metrics.follows``).
        environment_state: Also observe the joint state as ``observation.environment_state`` (ACT and
            Diffusion policies); switched on when the checkpoint at ``policy_path`` takes it.
        policy_path: The checkpoint folder to be evaluated (pass the same path as ``--policy.path``):
            its robot is checked against ``robot``, and its training dataset is the default reference.
        episode_length: Control steps per episode; None for ``sim.metrics.evaluation_steps`` of the
            reference episode's length (half as long again, for the pace check).
        collision_guard: Pass every target through the card's collision guard, which keeps it inside
            the joint limits and ``collision_margin_m`` clear of the floor and of the robot itself.
        collision_margin_m: The clearance (m) the collision guard keeps.
        render_width: Width (pixels) of ``render()``'s frames.
        render_height: Height (pixels) of ``render()``'s frames.
        features: The policy features of the env: one entry per ``observation.state`` entry of the
            reference dataset (its units: the chain's joints in rad, or a LeRobot arm's motors with
            its gripper), or of a dataset built for ``robot`` when no dataset is named yet.
        features_map: Env keys to LeRobot feature names.
    """

    task: str | None = "track"
    robot: str = "nao"
    dataset_root: str | None = None
    episode_index: int = 0
    substeps: int = 8
    position_gain: float = 0.3
    success_tolerance_m: float = 0.03
    environment_state: bool = False
    policy_path: str | None = None
    episode_length: int | None = None
    collision_guard: bool = True
    collision_margin_m: float = DEFAULT_MARGIN_M
    render_width: int = 160
    render_height: int = 120
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE, "environment_state": OBS_ENV_STATE}
    )

    def __post_init__(self) -> None:
        from lerobot_xekbc.kinematics.cards import load_card

        checkpoint = self._checkpoint()
        if checkpoint is not None and checkpoint.uses_environment_state:
            self.environment_state = True
        dof = self._state_size(load_card(self.robot))
        if checkpoint is not None and checkpoint.robots:
            # The policy's features: the shared vector, which the env processors map to the robot's joints.
            dof = len(next(iter(checkpoint.robots.values())).mask)
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(dof,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(dof,)),
        }
        if self.environment_state:
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(dof,))

    def _state_size(self, card) -> int:  # noqa: ANN001
        """Entries of the state and action: the reference dataset's, else a dataset of ``card``'s."""
        from lerobot_xekbc.datasets import STATE, is_dataset, read_info
        from lerobot_xekbc.kinematics.lerobot_units import card_units

        if self.dataset_root and is_dataset(self.dataset_root):
            shape = read_info(self.dataset_root).features.get(STATE, {}).get("shape")
            if shape:
                return int(shape[0])
        checkpoint = self._checkpoint()
        if checkpoint is not None and checkpoint.units is not None:
            return checkpoint.units.size
        return card_units(card).size

    def _checkpoint(self):  # noqa: ANN202
        if not self.policy_path:
            return None
        if not Path(self.policy_path).is_dir():
            raise XekbcError(
                f"env xekbc_pybullet: --env.policy_path {self.policy_path}: not a checkpoint folder "
                "(the pretrained_model folder given to --policy.path)"
            )
        from lerobot_xekbc.sim.checkpoint import read_checkpoint

        return read_checkpoint(self.policy_path)

    @property
    def package_name(self) -> str:
        """The module whose import registers the gym id."""
        return "lerobot_xekbc.envs"

    @property
    def gym_id(self) -> str:
        """The gymnasium id of the env."""
        return GYM_ID

    def resolved_dataset_root(self) -> Path:
        """``dataset_root``, else the checkpoint's training dataset."""
        if self.dataset_root:
            return Path(self.dataset_root)
        checkpoint = self._checkpoint()
        if checkpoint is not None and checkpoint.dataset_root is not None:
            return checkpoint.dataset_root
        raise XekbcError(
            "env xekbc_pybullet: no reference dataset; pass --env.dataset_root=ROOT "
            "(a dataset of the robot, e.g. outputs/demo/datasets/local/xekbc_nao) or --env.policy_path=CKPT"
        )

    @property
    def gym_kwargs(self) -> dict:
        """Arguments of the env's constructor."""
        return {
            "robot": self.robot,
            "dataset_root": str(self.resolved_dataset_root()),
            "episode_index": self.episode_index,
            "substeps": self.substeps,
            "position_gain": self.position_gain,
            "success_tolerance_m": self.success_tolerance_m,
            "environment_state": self.environment_state,
            "render_width": self.render_width,
            "render_height": self.render_height,
            "max_episode_steps": self.episode_length,
            "collision_guard": self.collision_guard,
            "collision_margin_m": self.collision_margin_m,
        }

    def check_policy(self) -> None:
        """Refuse a checkpoint trained for another robot than ``robot``, or at another frame rate
        than the reference episode's (the env steps at that rate)."""
        from lerobot_xekbc.datasets import is_dataset, read_info
        from lerobot_xekbc.kinematics.cards import load_card
        from lerobot_xekbc.sim.checkpoint import check_policy_rate, check_policy_robot

        checkpoint = self._checkpoint()
        if checkpoint is not None:
            from lerobot_xekbc.kinematics.lerobot_units import card_units

            card = load_card(self.robot)
            check_policy_robot(checkpoint, card.name, tuple(card.model.joint_names), card_units(card).size)
            if checkpoint.robots and not self.dataset_root:
                raise XekbcError(
                    f"env xekbc_pybullet: {checkpoint.path} was trained on {checkpoint.describe()}; pass "
                    f"--env.dataset_root=ROOT, a dataset of robot '{self.robot}' alone, as the reference"
                )
            root = self.resolved_dataset_root()
            if is_dataset(root):
                check_policy_rate(checkpoint, read_info(root).fps, f"env xekbc_pybullet: {root}")

    def get_env_processors(self):  # noqa: ANN201
        """LeRobot's env processors: none for a one-robot policy; for a cross-embodiment one, the
        robot's joints into the shared vector with its body, and its entries of the shared action
        back (``envs.shared_joints``)."""
        from lerobot.processor import PolicyProcessorPipeline

        checkpoint = self._checkpoint()
        if checkpoint is None or not checkpoint.robots:
            return super().get_env_processors()
        from lerobot_xekbc.envs.shared_joints import RobotJointsActionStep, SharedJointsObservationStep
        from lerobot_xekbc.kinematics.cards import load_card
        from lerobot_xekbc.kinematics.lerobot_units import card_units

        self.check_policy()
        card = load_card(self.robot)
        robot, units = checkpoint.robots[card.name], card_units(card)
        observe = SharedJointsObservationStep(robot, units, embodiment=checkpoint.uses_embodiment)
        return (
            PolicyProcessorPipeline(steps=[observe]),
            PolicyProcessorPipeline(steps=[RobotJointsActionStep(robot, units)]),
        )

    def create_envs(self, n_envs: int, use_async_envs: bool = False):  # noqa: ANN201
        """LeRobot's vector envs, after the robot check."""
        self.check_policy()
        return super().create_envs(n_envs, use_async_envs)
