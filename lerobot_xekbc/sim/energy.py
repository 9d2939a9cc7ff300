"""The human embodiment model's energy of joint trajectories (Fig. 20), when a trained model is given."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard


def trajectory_energies(
    model_dir: str | Path, card: RobotCard, trajectories: list[np.ndarray], fps: float
) -> list[np.ndarray]:
    """Per-frame energies of each joint trajectory (T, dof) under the embodiment model in ``model_dir``
    (NaN where the model gives none, e.g. the first and last frame)."""
    try:
        from lerobot_xekbc.embodiment import EmbodimentModel, robot_energy
    except ImportError as err:
        raise XekbcError(
            f"--embodiment-model {model_dir}: the embodiment model is not available ({err})"
        ) from None
    if not Path(model_dir).is_dir():
        raise XekbcError(f"--embodiment-model {model_dir}: not a folder (expected a saved embodiment model)")
    model = EmbodimentModel.from_pretrained(str(model_dir))
    return [
        np.asarray(robot_energy(model, card, np.asarray(q, float), fps=fps), dtype=float).reshape(-1)
        for q in trajectories
    ]
