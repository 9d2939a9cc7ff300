"""Trajectory imitation kinematics: one objective over the whole episode, solved on banded normal equations."""

from lerobot_xekbc.kinematics.trajectory.solver import TrajectoryIMK, TrajectoryIMKParams, TrajectorySolution

__all__ = ["TrajectoryIMK", "TrajectoryIMKParams", "TrajectorySolution"]
