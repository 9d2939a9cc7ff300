"""Seed ensembles of the human embodiment model: the spread of every score and the ranking with ties."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lerobot_xekbc.cli.demo_cmd import results_table
from lerobot_xekbc.cli.main import main
from lerobot_xekbc.demonstration import prepare
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.embodiment import EmbodimentConfig
from lerobot_xekbc.embodiment.calibration import HumanSplit
from lerobot_xekbc.embodiment.evaluate import HUMAN, EnergyTrace, GapEvaluation
from lerobot_xekbc.embodiment.features import human_features
from lerobot_xekbc.embodiment.run import evaluate_motions, run_gap
from lerobot_xekbc.embodiment.seeds import SeedSpread
from lerobot_xekbc.embodiment.selection import train_human_models
from lerobot_xekbc.retarget import retarget

TINY = EmbodimentConfig(hidden_dim=32, num_layers=2, epochs=6, seed=5)


@pytest.fixture(scope="module")
def demo():  # noqa: ANN201
    return prepare(synthesize_demo("circle", frames=150, laps=1.0, seed=1).sequence, path="circle150")


@pytest.fixture(scope="module")
def results(demo):  # noqa: ANN001, ANN201
    return {demo.path: [retarget(demo, robot) for robot in ("nao", "mh5")]}


def _evaluation(gaps: dict[str, float], offset: float) -> GapEvaluation:
    """A hand-made evaluation: the human at ``offset``, each robot's IMK motion ``gap`` above it."""
    frames = 12
    traces = [EnergyTrace(HUMAN, HUMAN, "d", 30.0, {"full": np.full(frames, offset)})]
    traces += [
        EnergyTrace(robot, "imk", "d", 30.0, {"full": np.full(frames, offset + gap)})
        for robot, gap in gaps.items()
    ]
    evaluation = GapEvaluation(traces)
    evaluation.calibrate()
    return evaluation


def test_adjacent_robots_closer_than_their_seed_spread_are_ties() -> None:
    # a and b swap places between seeds and differ by less than their spread; c is far above both;
    # the human's offset moves with the seed and must not count as spread (the gap cancels it).
    per_seed = [
        {"a": 1.0, "b": 1.2, "c": 5.0},
        {"a": 1.3, "b": 1.1, "c": 5.1},
        {"a": 0.9, "b": 1.3, "c": 4.9},
    ]
    spread = SeedSpread((0, 1, 2), tuple(_evaluation(g, 10.0 * k) for k, g in enumerate(per_seed)))
    assert spread.ranking("imk") == [["a", "b"], ["c"]]
    assert spread.ranking_text("imk") == "a = b < c"
    assert [spread.rank_of(r, "imk") for r in "abc"] == ["1=", "1=", "3"]
    gap_c = spread.gap("c", "imk")
    assert gap_c.mean == pytest.approx(5.0) and gap_c.std == pytest.approx(0.1)
    assert (gap_c.low, gap_c.high) == (pytest.approx(4.9), pytest.approx(5.1))
    assert spread.energy("c", "imk").std == pytest.approx(np.std([5.0, 15.1, 24.9], ddof=1))
    assert spread.order_holds("a", "b", "imk") == 2
    # with the seeds agreeing closely, the same means are an order, not a tie
    tight = [{"a": 1.0, "b": 1.2, "c": 5.0}, {"a": 1.01, "b": 1.21, "c": 5.0}]
    assert SeedSpread((0, 1), tuple(_evaluation(g, 0.0) for g in tight)).ranking_text("imk") == "a < b < c"


def test_run_gap_trains_one_model_per_seed_and_reports_their_spread(demo, results, tmp_path: Path) -> None:  # noqa: ANN001
    gap = run_gap([demo], results, tmp_path / "gap", TINY, record=False, progress=False, seeds_count=3)
    spread = gap.spread
    assert spread.seeds == (5, 6, 7) and spread.primary is gap.evaluation
    report = json.loads((tmp_path / "gap" / "report.json").read_text())
    seeds = report["seeds"]
    assert seeds["seeds"] == [5, 6, 7]
    entry = seeds["embodiments"]["mh5"]["imk"]
    energies = entry["energy_mean"]["per_seed"]
    # the first seed is the primary model, whose means the rest of the report gives
    assert energies[0] == pytest.approx(report["embodiments"]["mh5"]["imk"]["full"]["mean"])
    assert entry["energy_mean"]["std"] == pytest.approx(np.std(energies, ddof=1))
    assert entry["energy_mean"]["min"] == pytest.approx(min(energies))
    assert len(set(energies)) == 3  # three different models
    percentiles = entry["human_percentile"]["per_seed"]
    assert all(0 <= p <= 100 for p in percentiles)
    gaps = entry["gap_to_human"]["per_seed"]
    human = seeds["embodiments"]["human"]["human"]["energy_mean"]["per_seed"]
    np.testing.assert_allclose(gaps, np.subtract(energies, human))
    # an extra seed's model is the one that seed trains on its own
    alone = train_human_models([demo], replace(TINY, seed=7))[0]
    humans = [human_features(demo.motion, TINY.max_units, demo.sequence.fps, HUMAN)]
    evaluation = evaluate_motions(alone, [demo], humans, results, [], {}, HumanSplit())
    assert evaluation.mean("mh5", "imk") == pytest.approx(energies[2], rel=1e-6)
    assert sorted(r for group in seeds["ranking"]["imk"] for r in group) == ["mh5", "nao"]
    markdown = (tmp_path / "gap" / "report.md").read_text()
    assert "### Over 3 seeds (5, 6, 7)" in markdown and "Ranking over seeds, IMK:" in markdown
    # the main job's results table gives the calibrated score with its spread
    table = results_table(results[demo.path], gap, {})
    pct = spread.percentile("mh5", "imk")
    assert f"| {pct.mean:.0f} ± {pct.std:.0f} (3 seeds) |" in table
    assert f"| {spread.rank_of('mh5', 'imk')} (3) |" in table


def test_xekbc_gap_seeds_option(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    demo = tmp_path / "demo"
    assert main(["make-demo", str(demo), "--frames", "60"]) == 0
    common = ["gap", str(demo), "--robot", "nao", "--epochs", "2", "--hidden-dim", "16", "--layers", "1"]
    assert main([*common, "--out", str(tmp_path / "zero"), "--seeds", "0"]) == 2
    assert "--seeds 0" in capsys.readouterr().err
    out = tmp_path / "two"
    assert main([*common, "--out", str(out), "--seeds", "2", "--extra-seed-epochs", "1", "--no-rrd"]) == 0
    assert "### Over 2 seeds (0, 1)" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert report["model"]["ensemble"] == {"seeds": [0, 1], "extra_seed_epochs": 1}
    model = str(out / "embodiment_model")
    args = [*common, "--out", str(tmp_path / "mixed"), "--seeds", "2", "--embodiment-model", model]
    assert main(args) == 2
    assert "--seeds trains models" in capsys.readouterr().err
