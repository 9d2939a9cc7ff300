"""X-EKBC for LeRobot: cross-embodiment kinematic behavioral cloning.

Human BODY25 demonstrations become per-robot LeRobot datasets through the joint matrix and
imitation kinematics; an IBC energy policy trains on them with ``lerobot-train``; an energy
model of the human body measures each robot's embodiment gap.

The top level stays light (no torch, Pinocchio or LeRobot import) so that LeRobot's plugin
discovery and the command line start fast.
"""

__version__ = "0.1.0"
