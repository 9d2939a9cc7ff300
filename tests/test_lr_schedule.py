"""``lr_schedule``: a constant learning rate, or LeRobot's cosine decay fitted to the run's steps,
in ``lerobot-train`` and in the in-process trainer alike."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest
import torch
from policy_fixtures import small_lerobot_train

from lerobot_xekbc.policy import XekbcIBCConfig


def _learning_rates(config: XekbcIBCConfig, steps: int) -> list[float]:
    """The learning rate of each of ``steps`` updates under ``config``'s scheduler preset."""
    weight = torch.nn.Parameter(torch.zeros(1))
    optimiser = torch.optim.Adam([weight], lr=config.optimizer_lr)
    scheduler = config.get_scheduler_preset().build(optimiser, steps)
    rates = []
    for _ in range(steps):
        rates.append(optimiser.param_groups[0]["lr"])
        optimiser.step()
        scheduler.step()
    rates.append(optimiser.param_groups[0]["lr"])
    return rates


def test_a_constant_rate_has_no_scheduler_and_a_cosine_one_ends_at_its_fraction() -> None:
    assert XekbcIBCConfig().get_scheduler_preset() is None
    config = XekbcIBCConfig(lr_schedule="cosine", optimizer_lr=1e-3, lr_decay_fraction=0.1)
    for steps in (40, 1200):  # fitted to the run, whatever its length
        rates = _learning_rates(config, steps)
        assert rates[0] == pytest.approx(1e-3)
        assert rates[steps // 2] == pytest.approx(0.55e-3, rel=1e-2)
        assert rates[-1] == pytest.approx(1e-4)
        assert all(later <= earlier for earlier, later in itertools.pairwise(rates))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"lr_schedule": "linear"}, "lr_schedule must be one of"),
        ({"lr_decay_fraction": 1.5}, "in \\[0, 1\\]"),
    ],
)
def test_a_schedule_that_cannot_work_is_refused(options: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        XekbcIBCConfig(**options)


def test_lerobot_train_decays_the_rate_over_its_steps(tmp_path: Path) -> None:
    run = small_lerobot_train(
        tmp_path,
        "cosine",
        "--policy.lr_schedule=cosine",
        "--policy.optimizer_lr=0.002",
        "--policy.lr_decay_fraction=0.25",
    )
    assert run.returncode == 0, run.stderr[-3000:]
    state = tmp_path / "cosine" / "checkpoints" / "last" / "training_state" / "scheduler_state.json"
    saved = json.loads(state.read_text())
    assert saved["last_epoch"] == 2
    assert saved["_last_lr"] == [pytest.approx(0.0005)]  # 0.25 of 0.002 after the run's two steps
