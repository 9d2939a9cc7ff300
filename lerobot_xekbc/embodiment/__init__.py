"""The demonstrator's embodiment model and the embodiment-gap evaluation (paper phases c-d, §3.4.2, §4.2).

The model is an energy E(s, a) on the shared EBM core, trained on the human's motion; robot motions
are scored with it, and a robot's energy above the human's measures its embodiment gap.
"""

from lerobot_xekbc.embodiment.config import ABLATIONS, EmbodimentConfig
from lerobot_xekbc.embodiment.evaluate import GapEvaluation, motion_energy, robot_energy
from lerobot_xekbc.embodiment.features import EmbodimentMotion, human_features, robot_features, state_action
from lerobot_xekbc.embodiment.model import EmbodimentModel
from lerobot_xekbc.embodiment.train import train_embodiment_model

__all__ = [
    "ABLATIONS",
    "EmbodimentConfig",
    "EmbodimentModel",
    "EmbodimentMotion",
    "GapEvaluation",
    "human_features",
    "motion_energy",
    "robot_energy",
    "robot_features",
    "state_action",
    "train_embodiment_model",
]
