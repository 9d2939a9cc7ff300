"""LeRobot robot plugin: ``--robot.type=xekbc_sim``, one of the project's robot cards in PyBullet.

Importing the package registers the robot's config with LeRobot's ``RobotConfig`` choices; LeRobot's
factory finds the ``XekbcSim`` class here by the config's name.
"""

from lerobot_robot_xekbc.config_xekbc_sim import XekbcSimConfig
from lerobot_robot_xekbc.xekbc_sim import XekbcSim

__all__ = ["XekbcSim", "XekbcSimConfig"]
