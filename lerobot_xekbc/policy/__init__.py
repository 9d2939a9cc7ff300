"""The ``xekbc_ibc`` LeRobot policy: implicit behavioral cloning on joint positions (§3.4.2, eq. 31).

Importing this package registers the policy type, its counter-example choices and its processor
steps with LeRobot.
"""

from lerobot_xekbc.policy.configuration_xekbc_ibc import XekbcIBCConfig
from lerobot_xekbc.policy.modeling_xekbc_ibc import XekbcIBCPolicy
from lerobot_xekbc.policy.normalisation import JointStepNormaliser, JointStepStatistics, fit_statistics
from lerobot_xekbc.policy.processor_xekbc_ibc import make_xekbc_ibc_pre_post_processors

__all__ = [
    "JointStepNormaliser",
    "JointStepStatistics",
    "XekbcIBCConfig",
    "XekbcIBCPolicy",
    "fit_statistics",
    "make_xekbc_ibc_pre_post_processors",
]
