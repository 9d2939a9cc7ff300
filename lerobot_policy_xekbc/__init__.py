"""LeRobot plugin entry point.

LeRobot imports every installed distribution named ``lerobot_policy_*`` by that name; this module
is what it imports. It registers the ``xekbc_ibc`` policy, whose code lives in ``lerobot_xekbc``,
the ``xekbc_pybullet`` env (``lerobot-eval --env.type=xekbc_pybullet``) and the ``xekbc_sim`` robot
(``lerobot-replay --robot.type=xekbc_sim``, ``lerobot-rollout``).
"""

import lerobot_robot_xekbc  # noqa: F401  (registers the xekbc_sim robot)
from lerobot_xekbc.envs.configuration import XekbcPyBulletEnvConfig
from lerobot_xekbc.policy import XekbcIBCConfig, XekbcIBCPolicy, make_xekbc_ibc_pre_post_processors

__all__ = ["XekbcIBCConfig", "XekbcIBCPolicy", "XekbcPyBulletEnvConfig", "make_xekbc_ibc_pre_post_processors"]
