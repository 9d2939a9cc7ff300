"""The env's processors for a policy trained on a cross-embodiment dataset: LeRobot's ``lerobot-eval``
runs them between the env and the policy's own processors.

The env observes and commands one robot's own joints (its dataset's units); the policy speaks the
merged dataset's shared joint vector. ``SharedJointsObservationStep`` puts the robot's joints at
their entries (0 elsewhere) and adds its ``observation.embodiment``; ``RobotJointsActionStep`` takes
its entries of the shared action back, in its units. ``sim.controllers.PolicyController`` does the
same for ``xekbc sim-eval``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import ObservationProcessorStep, PolicyActionProcessorStep
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from torch import Tensor

from lerobot_xekbc.datasets.reader import EMBODIMENT, MergedRobot
from lerobot_xekbc.kinematics.lerobot_units import DatasetUnits


@dataclass
class SharedJointsObservationStep(ObservationProcessorStep):
    """The robot's joint state (B, dof) in its units to the shared vector (B, size) in rad, and its
    fixed ``observation.embodiment`` (B, E)."""

    robot: MergedRobot
    units: DatasetUnits
    embodiment: bool = True

    def _shared(self, q: Tensor) -> Tensor:
        chain = self.units.to_chain(q.detach().cpu().numpy().astype(float))
        return torch.as_tensor(self.robot.shared(chain), device=q.device)

    def observation(self, observation: dict) -> dict:
        out = dict(observation)
        for key in (OBS_STATE, OBS_ENV_STATE):
            if key in out:
                out[key] = self._shared(out[key])
        if self.embodiment and OBS_STATE in out:
            batch = out[OBS_STATE].shape[0]
            body = torch.as_tensor(self.robot.embodiment, device=out[OBS_STATE].device)
            out[EMBODIMENT] = body.unsqueeze(0).expand(batch, -1).clone()
        return out

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@dataclass
class RobotJointsActionStep(PolicyActionProcessorStep):
    """The robot's entries of the shared action (B, size), back in its units (B, dof)."""

    robot: MergedRobot
    units: DatasetUnits

    def action(self, action: Tensor) -> Tensor:
        shared = action.detach().cpu().numpy().astype(float)
        own = self.units.from_chain(np.atleast_2d(self.robot.joints(shared)))
        return torch.as_tensor(own, dtype=action.dtype, device=action.device).reshape(*shared.shape[:-1], -1)

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features
