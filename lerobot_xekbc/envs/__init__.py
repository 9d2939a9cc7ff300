"""Gymnasium environments of the simulated robots (registered on import, PyBullet loaded lazily)."""

from __future__ import annotations

import gymnasium as gym

GYM_ID = "xekbc/PyBulletTrack-v0"

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_xekbc.envs.pybullet_env:XekbcPyBulletEnv")

__all__ = ["GYM_ID"]
