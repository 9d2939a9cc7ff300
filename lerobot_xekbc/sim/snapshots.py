"""Snapshots of a rollout at the times (i)-(iv), rendered headless by PyBullet's CPU renderer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_xekbc.sim.figures import save_snapshots, snapshot_frames
from lerobot_xekbc.sim.rollout import Rollout
from lerobot_xekbc.sim.simulation import ArmSimulation

REFERENCE_RGBA = (0.15, 0.65, 0.3, 1.0)
ROLLOUT_RGBA = (0.15, 0.4, 0.85, 1.0)
MARKERS = 48


def render_snapshots(
    sim: ArmSimulation,
    rollout: Rollout,
    reference_path: np.ndarray,
    path: str | Path,
    size: tuple[int, int] = (400, 320),
) -> Path:
    """Pose the simulated robot at frames (i)-(iv) beside its reference and rollout paths; one PNG."""
    every = max(1, len(reference_path) // MARKERS)
    spread = float(np.sqrt(((reference_path - reference_path.mean(axis=0)) ** 2).sum(axis=1).mean()))
    radius = max(0.003, 0.05 * spread)
    sim.add_markers(reference_path[::every], REFERENCE_RGBA, radius)
    sim.add_markers(rollout.positions[::every], ROLLOUT_RGBA, radius * 0.8)
    points = np.concatenate(
        [reference_path, rollout.positions] + [sim.model.joint_origins(q) for q in rollout.q[::every]]
    )
    target = sim.to_world(points).mean(axis=0)
    eye = sim.camera_eye(target, points)
    frames = snapshot_frames(len(rollout.q))
    images = []
    for frame in frames:
        sim.place(rollout.q[frame])
        images.append(sim.render(size[0], size[1], target=target, eye=eye))
    return save_snapshots(sim.card.name, images, [f / rollout.fps for f in frames], path)
