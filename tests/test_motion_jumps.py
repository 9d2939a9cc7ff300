"""Jumps of a robot's end-effector path: found on a synthetic path, and reported by ``build-dataset``
for the SO-101 on a real-looking take, where its retargeting changes between two reaches of a pose
it cannot attain, and not for AMIR on the same take."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lerobot_xekbc.retarget.jumps import end_effector_jumps

FPS = 60.0


def circle(seconds: float = 6.0, radius: float = 0.1, speed_up: float = 1.0) -> np.ndarray:
    """A circle drawn once in ``seconds`` at ``FPS``; its second half ``speed_up`` times faster."""
    t = np.arange(int(seconds * FPS)) / FPS
    rate = np.where(t < seconds / 2, 1.0, speed_up)
    phase = np.cumsum(rate) / np.sum(rate) * 2 * np.pi
    return np.stack([radius * np.cos(phase), radius * np.sin(phase), 0 * phase], axis=1)


def test_a_smooth_path_has_no_jump_even_where_it_speeds_up() -> None:
    assert end_effector_jumps(circle(), FPS) is None
    assert end_effector_jumps(circle(speed_up=6.0), FPS) is None  # a fast segment is no jump
    assert end_effector_jumps(np.zeros((100, 3)), FPS) is None  # a still arm


def test_a_step_of_a_few_centimetres_in_one_frame_is_a_jump_at_that_frame() -> None:
    path = circle()
    path[200:] += [0.0, 0.0, 0.03]  # the path leaves frame 199 30 mm higher
    jumps = end_effector_jumps(path, FPS)
    assert jumps is not None and jumps.frames == (199,)
    assert jumps.longest_m == pytest.approx(0.03, abs=0.002) and jumps.ratio > 10
    small = circle()
    small[200:] += [0.0, 0.0, 0.006]  # 6 mm: too short to count, whatever the ratio
    assert end_effector_jumps(small, FPS) is None


def _build(capture: Path, out: Path, capsys, *options: str) -> str:  # noqa: ANN001
    from lerobot_xekbc.cli.main import main

    assert main(["build-dataset", str(capture), "--fps", "60", "--out", str(out), *options]) == 0
    return capsys.readouterr().out


@pytest.mark.slow
def test_build_dataset_warns_of_the_so101s_jumps_on_a_real_looking_take(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    from test_executable_retargeting import add_spectator, capture_like

    from lerobot_xekbc.skeleton import write_openpose_folder

    capture = tmp_path / "take5"
    write_openpose_folder(capture_like(seed=5), capture, prefix="take", units="mm")
    add_spectator(capture)
    printed = _build(capture, tmp_path / "default", capsys, "--robot", "so101", "--robot", "amir")
    warnings = [line for line in printed.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and warnings[0].startswith(f"warning: so101: {capture}: episode 0"), printed
    frames = [int(f) for f in warnings[0].rsplit(":", 1)[1].split(" of ")[0].split(",")]
    assert len(frames) >= 2 and any(40 <= f <= 70 for f in frames), warnings  # where take 5's reach changes
    assert "--imk acceleration_weight" in printed
    assert (tmp_path / "default" / "local" / "xekbc_so101" / "meta" / "info.json").is_file()  # still written

    smoothed = _build(
        capture, tmp_path / "smoothed", capsys, "--robot", "so101", "--imk", "acceleration_weight=1e-6"
    )
    assert "warning:" not in smoothed, smoothed
