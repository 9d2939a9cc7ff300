"""``build-dataset`` leaves a policy speed to catch up with: its references keep each joint step
within ``DATASET_VELOCITY_FRACTION`` of the speed limits, where the trajectory solver alone keeps
0.97, and ``--imk velocity_fraction`` says otherwise. Checked on AMIR on a real-looking take, whose
demonstrator moves faster than AMIR may."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_xekbc.cli.build_dataset_cmd import DATASET_VELOCITY_FRACTION


def _reference_speeds(root: Path) -> tuple[np.ndarray, float]:
    """Each frame's fastest joint as a fraction of its speed limit, and the recorded solver fraction."""
    from lerobot_xekbc.kinematics.cards import load_card
    from lerobot_xekbc.sim.reference import load_reference

    reference = load_reference(root)
    limits = load_card(reference.robot).model.velocity_limit
    speeds = np.abs(np.diff(np.asarray(reference.q), axis=0)) * reference.fps / limits
    saved = json.loads((root / "meta" / "xekbc.json").read_text())["retargeting_params"]
    return speeds.max(axis=1), saved["trajectory"]["velocity_fraction"]


@pytest.mark.slow
def test_build_dataset_keeps_amirs_reference_off_its_speed_limits(tmp_path: Path) -> None:
    from test_executable_retargeting import add_spectator, capture_like

    from lerobot_xekbc.cli.main import main
    from lerobot_xekbc.skeleton import write_openpose_folder

    capture = tmp_path / "take3"
    write_openpose_folder(capture_like(seed=3), capture, prefix="take", units="mm")
    add_spectator(capture)
    frames = {}
    for name, options in {"default": [], "solver": ["--imk", "velocity_fraction=0.97"]}.items():
        out = tmp_path / name
        assert (
            main(
                ["build-dataset", str(capture), "--fps", "60", "--robot", "amir", "--out", str(out), *options]
            )
            == 0
        )
        speeds, fraction = _reference_speeds(out / "local" / "xekbc_amir")
        assert fraction == (DATASET_VELOCITY_FRACTION if name == "default" else 0.97)
        assert speeds.max() <= 1.0 + 1e-6  # executable either way
        frames[name] = int((speeds > 0.9).sum())
    # the solver's own fraction runs a joint near its limit most of the take (331 of 479 frames);
    # build-dataset's default leaves a policy room in most of them (88)
    assert frames["solver"] > len(speeds) / 2
    assert frames["default"] < frames["solver"] / 2, frames
