"""The low-pass cut-off chosen from a capture's keypoints (``--smooth auto``).

Synthetic captures carry the true arm path, so the chosen cut-off is judged by what it is for: the
fitted wrist's distance to the truth, against the default fixed 4 Hz.
"""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_xekbc.cli.demo_options import add_demo_arguments, demo_options
from lerobot_xekbc.demonstration import (
    AUTO_SMOOTHING,
    DEFAULT_SMOOTHING,
    DemonstrationOptions,
    prepare,
    summarize,
)
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.skeleton import REQUIRED_KEYPOINTS, fill_gaps
from lerobot_xekbc.skeleton.cutoff import FALLBACK_HZ, MAX_CUTOFF_HZ, MIN_CUTOFF_HZ, choose_cutoff

# (motion, frames, fps, laps, keypoint noise m, dropped runs, seed): unlike captures.
CAPTURES = {
    "noisy, slow, low rate": ("line", 400, 25.0, 3.0, 0.02, 10, 13),
    "noisy, short, fast": ("figure8", 99, 30.0, 1.5, 0.015, 6, 11),
    "long": ("circle", 1247, 50.0, 6.0, 0.012, 24, 12),
    "clean mocap rate": ("figure8", 600, 100.0, 3.0, 0.001, 0, 1),
}


def _demo(name: str):  # noqa: ANN202
    motion, frames, fps, laps, jitter, dropped, seed = CAPTURES[name]
    return synthesize_demo(motion, frames, fps, laps=laps, jitter_m=jitter, dropped=dropped, seed=seed)


def _wrist_error(truth, smoothing: float | str | None) -> float:  # noqa: ANN001
    """RMS distance (m) of the fitted arm's wrist keypoint to the true path, in the torso frame."""
    motion = prepare(truth.sequence, DemonstrationOptions(smoothing_hz=smoothing)).motion
    return float(np.sqrt(np.mean(np.sum((motion.wrist - motion.shoulder - truth.hand_path) ** 2, axis=1))))


@pytest.mark.parametrize("name", list(CAPTURES))
def test_the_chosen_cut_off_fits_the_true_arm_at_least_as_well_as_4_hz(name: str) -> None:
    truth = _demo(name)
    chosen, fixed = _wrist_error(truth, AUTO_SMOOTHING), _wrist_error(truth, 4.0)
    assert chosen <= 1.02 * fixed
    if CAPTURES[name][4] >= 0.01:  # centimetre noise: the fixed cut-off keeps much of it
        assert chosen < 0.8 * fixed


def test_the_noise_estimate_is_near_the_planted_noise_and_a_noisier_capture_is_cut_lower() -> None:
    choices = {}
    for name in CAPTURES:
        truth = _demo(name)
        choices[name] = choose_cutoff(fill_gaps(truth.sequence, keypoints=list(REQUIRED_KEYPOINTS)))
        assert choices[name].noise_m == pytest.approx(CAPTURES[name][4], rel=0.25)
        assert MIN_CUTOFF_HZ <= choices[name].hz <= MAX_CUTOFF_HZ
    assert choices["clean mocap rate"].hz > 2 * choices["noisy, short, fast"].hz
    assert choices["noisy, short, fast"].hz > choices["noisy, slow, low rate"].hz


def test_the_choice_is_stated_in_the_provenance_and_the_summary() -> None:
    demo = prepare(_demo("noisy, short, fast").sequence, DemonstrationOptions(smoothing_hz=AUTO_SMOOTHING))
    notes = [note for note in demo.notes if note.startswith("positions low-pass filtered")]
    assert len(notes) == 1 and "chosen from the keypoints" in notes[0] and "noise about" in notes[0]
    assert summarize(demo)["smoothing_hz"] == demo.smoothing_hz != 4.0
    assert f"cutoff {demo.smoothing_hz:g} Hz" in notes[0]
    fixed = prepare(_demo("noisy, short, fast").sequence, DemonstrationOptions(smoothing_hz=3.0))
    assert fixed.smoothing_hz == 3.0 and summarize(fixed)["smoothing_hz"] == 3.0
    assert prepare(_demo("long").sequence, DemonstrationOptions(smoothing_hz=None)).smoothing_hz is None


def test_a_capture_too_short_to_estimate_from_takes_the_fixed_cut_off_and_says_so() -> None:
    truth = synthesize_demo("circle", frames=12, fps=30.0, jitter_m=0.01, dropped=0, seed=2)
    choice = choose_cutoff(truth.sequence)
    assert choice.hz == FALLBACK_HZ and np.isnan(choice.noise_m)
    assert "too few observed frames" in choice.note


def test_the_command_line_takes_auto_a_number_or_zero_and_refuses_anything_else() -> None:
    import argparse

    parser = argparse.ArgumentParser()
    add_demo_arguments(parser)
    assert demo_options(parser.parse_args([])).smoothing_hz == DEFAULT_SMOOTHING == 4.0
    assert demo_options(parser.parse_args(["--smooth", "AUTO"])).smoothing_hz == AUTO_SMOOTHING
    assert demo_options(parser.parse_args(["--smooth", "2.5"])).smoothing_hz == 2.5
    assert demo_options(parser.parse_args(["--smooth", "0"])).smoothing_hz is None
    with pytest.raises(SystemExit):
        parser.parse_args(["--smooth", "strong"])
    with pytest.raises(XekbcError, match="smoothing_hz must be a number of Hz or 'auto'"):
        DemonstrationOptions(smoothing_hz="strong")
