"""Phase d over the retargeting balance: the candidates swept per robot and the most human-like chosen."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lerobot_xekbc.cli.main import main
from lerobot_xekbc.datasets import STATE, read_frames, read_info
from lerobot_xekbc.demonstration import load_demonstration, prepare
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.embodiment import EmbodimentConfig, motion_energy, robot_features, train_embodiment_model
from lerobot_xekbc.embodiment.calibration import HumanCalibration
from lerobot_xekbc.embodiment.selection import (
    CandidateScore,
    EnergyScorer,
    Trajectory,
    sweep_balance,
    sweep_params,
    train_human_models,
)
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics import RobotCard, load_card
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.retarget.retarget import RetargetParams

WEIGHTS = (0.1, 10.0)  # motions an energy model tells apart: 1.8 rad RMS between them on AMIR


@pytest.fixture(scope="module")
def demo():  # noqa: ANN201
    return prepare(synthesize_demo("circle", frames=75, laps=1.0, seed=1).sequence, path="circle75")


@pytest.fixture(scope="module")
def amir() -> RobotCard:
    return load_card("amir")


def test_an_energy_model_trained_on_one_balance_picks_that_balance(demo, amir) -> None:  # noqa: ANN001
    """A model trained on AMIR's trajectory IMK motion at joint weight 0.1 (the known answer),
    calibrated on that motion's frames, scores it most like its own among IK, JAM, the default IMK
    and the sweep 0.1 / 10. (Between 0.1 and 0.001, 0.06 rad RMS apart, a 64 x 2 model's choice
    depends on its seed and the CPU's arithmetic: an energy model may score a smoother neighbour of
    its training motion as more typical than the motion itself.)"""
    known = 0.1
    motion = robot_features(amir, retarget(demo, amir, sweep_params(RetargetParams(), known)).imk.q, 4, 30.0)
    config = EmbodimentConfig(hidden_dim=64, num_layers=2, epochs=40, seed=0)
    model, _ = train_embodiment_model([motion], config, progress=False)
    scorer = EnergyScorer((model,), (HumanCalibration.from_energies(motion_energy(model, motion)),))
    sweep = sweep_balance([demo], amir, scorer, joint_weights=WEIGHTS)
    assert [c.label for c in sweep.candidates] == ["IK", "JAM", "IMK", "w=0.1", "w=10"]
    assert sweep.choice.label == "w=0.1" and sweep.choice.joint_weight == known
    # the selection is at least as human-like as the best of IK, JAM and IMK
    best = min((sweep.labelled(m).score for m in ("IK", "JAM", "IMK")), key=CandidateScore.key)
    assert sweep.choice.score.key() <= best.key()
    # every swept candidate is solved at exactly its weight, and the weights give different motions
    for candidate in sweep.swept():
        assert candidate.params.trajectory.joint_weight == candidate.joint_weight
        assert candidate.params.trajectory.joint_weight_doublings == 0
    low, high = sweep.labelled("w=0.1").results[0].imk.q, sweep.labelled("w=10").results[0].imk.q
    assert np.abs(low - high).max() > 0.05


def test_a_hand_made_scorer_picks_its_reference_balance(demo, amir) -> None:  # noqa: ANN001
    """A scorer that measures the distance to the joint weight 0.01 motion picks w=0.01; one that
    prefers JAM's copied angles picks JAM, an end of the continuum."""
    reference = retarget(demo, amir, sweep_params(RetargetParams(), 0.01)).imk.q

    def distance_to(q_ref: np.ndarray):  # noqa: ANN202
        def score(card: RobotCard, trajectories: list[Trajectory]) -> CandidateScore:
            d = float(np.mean([np.abs(t.q - q_ref).mean() for t in trajectories]))
            return CandidateScore(100.0 * d, d)

        return score

    sweep = sweep_balance([demo], amir, distance_to(reference), joint_weights=(0.1, 0.001, 0.01))
    assert sweep.choice.label == "w=0.01" and sweep.choice.score.percentile == 0.0
    assert [c.joint_weight for c in sweep.swept()] == [0.001, 0.01, 0.1]
    jam = sweep.labelled("JAM").results[0].jam.q
    base = sweep.labelled("JAM").results
    again = sweep_balance([demo], amir, distance_to(jam), joint_weights=(0.01,), base=base)
    assert again.choice.label == "JAM" and again.choice.method == "jam"
    with pytest.raises(XekbcError, match="trajectory IMK's joint_weight"):
        sweep_balance([demo], amir, distance_to(jam), RetargetParams(solver="paper"))
    with pytest.raises(XekbcError, match="positive"):
        sweep_balance([demo], amir, distance_to(jam), joint_weights=(0.0,), base=base)


def test_retarget_and_build_dataset_select_by_energy(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "demo"
    assert main(["make-demo", str(path), "--frames", "45"]) == 0
    demo = load_demonstration(path)
    model = train_human_models([demo], EmbodimentConfig(hidden_dim=16, num_layers=1, epochs=2))[0]
    model.save_pretrained(tmp_path / "model")
    options = [
        "--select-by-energy",
        "--selection-model",
        str(tmp_path / "model"),
        "--joint-weights",
        "0.001,0.1",
    ]
    out = tmp_path / "retarget"
    assert main(["retarget", str(path), "--robot", "nao", "--out", str(out), "--no-rrd", *options]) == 0
    printed = capsys.readouterr().out
    assert "nao: chose" in printed and "| nao | w=0.1 | 0.1 |" in printed
    chosen = json.loads((out / "energy_selection.json").read_text())["nao"]
    keys = [(c["percentile"], c["energy"]) for c in chosen["candidates"]]
    assert (chosen["chosen"]["percentile"], chosen["chosen"]["energy"]) == min(keys)
    assert (out / "energy_balance.png").stat().st_size > 10_000 and (out / "nao.npz").exists()

    data = tmp_path / "data"
    assert main(["build-dataset", str(path), "--robot", "nao", "--out", str(data), *options]) == 0
    capsys.readouterr()
    again = json.loads((data / "energy_selection.json").read_text())["nao"]["chosen"]
    assert again == chosen["chosen"]  # the same model scores the same candidates
    info = read_info(data / "local" / "xekbc_nao")
    state = read_frames(info, (STATE,))[STATE]
    weight = again["joint_weight"]
    params = (
        RetargetParams() if again["label"] in ("IK", "JAM", "IMK") else sweep_params(RetargetParams(), weight)
    )
    q = getattr(retarget(demo, "nao", params), again["method"]).q  # read at 4 Hz, as the model's scale holds
    np.testing.assert_allclose(state, q[: len(state)], atol=1e-5)
    bad = ["build-dataset", str(path), "--robot", "nao", "--out", str(tmp_path / "x"), "--select-by-energy"]
    assert main([*bad, "--selection-seeds", "0"]) == 2
    assert "--selection-seeds 0" in capsys.readouterr().err
