"""The SO-101's training template on a real-looking take: its references move its joints far more
than the paper robots' (80 degrees of elbow and wrist flex on an 8 s take, steps to 7 degrees a
frame where the take's pose is out of its reach), and three times the demo's state noise keeps its
closed loop from running away."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

SEED = 2  # with the demo's state noise (0.01 rad) this seed's policy runs away on take 5 (1.47, pace 0.10)


def test_the_so101_follows_a_real_looking_take_with_its_template(tmp_path: Path) -> None:
    """Take 5 (60 fps, a second person, gaps), ``build-dataset``'s defaults, the ``so101`` template as
    ``train-config`` gives it (the clock, its state noise, 1,200 steps), rolled out by sim-eval."""
    from take_policies import sim_eval_on_take

    run = sim_eval_on_take(tmp_path, "so101", take=5, seed=SEED, template="so101")
    assert run.train["policy"]["state_noise_std"] == pytest.approx(0.03)
    assert run.train["policy"]["clock_input"] is True and run.train["steps"] == 1200
    metrics = run.metrics
    print(f"aligned {metrics['aligned_distance_normalised']:.3f}, pace {metrics['pace']:.2f}")
    assert metrics["follows"], (metrics["aligned_distance_normalised"], metrics["pace"])
    assert metrics["aligned_distance_normalised"] <= 0.15
