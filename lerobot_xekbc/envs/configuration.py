"""The LeRobot ``EnvConfig`` ``xekbc_pybullet``: ``lerobot-eval --env.type=xekbc_pybullet --env.robot=NAME``.

The reference episode comes from ``--env.dataset_root`` or, when it is not given, from the dataset
the evaluated checkpoint (``--policy.path``) was trained on. Before any env is built, a checkpoint
trained for another robot is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_xekbc.envs import GYM_ID
from lerobot_xekbc.errors import XekbcError


def _cli_policy_path() -> str | None:
    """The ``--policy.path`` of the running LeRobot command, if any."""
    try:
        from lerobot.configs import parser

        return parser.get_path_arg("policy")
    except Exception:
        return None


@EnvConfig.register_subclass("xekbc_pybullet")
@dataclass
class XekbcPyBulletEnvConfig(EnvConfig):
    """One robot card simulated in PyBullet, tracking an episode of its dataset."""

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
    render_width: int = 160
    render_height: int = 120
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE, "environment_state": OBS_ENV_STATE}
    )

    def __post_init__(self) -> None:
        from lerobot_xekbc.kinematics.cards import load_card

        self.policy_path = self.policy_path or _cli_policy_path()
        checkpoint = self._checkpoint()
        if checkpoint is not None and checkpoint.uses_environment_state:
            self.environment_state = True
        dof = load_card(self.robot).model.dof
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(dof,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(dof,)),
        }
        if self.environment_state:
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(dof,))

    def _checkpoint(self):  # noqa: ANN202
        if not self.policy_path or not Path(self.policy_path).is_dir():
            return None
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
            "(a dataset of the robot, e.g. outputs/demo/datasets/local/xekbc_nao)"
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
        }

    def check_policy(self) -> None:
        """Refuse a checkpoint trained for another robot than ``robot``."""
        from lerobot_xekbc.kinematics.cards import load_card
        from lerobot_xekbc.sim.checkpoint import check_policy_robot

        checkpoint = self._checkpoint()
        if checkpoint is not None:
            card = load_card(self.robot)
            check_policy_robot(checkpoint, card.name, tuple(card.model.joint_names))

    def create_envs(self, n_envs: int, use_async_envs: bool = False):  # noqa: ANN201
        """LeRobot's vector envs, after the robot check."""
        self.check_policy()
        return super().create_envs(n_envs, use_async_envs)
