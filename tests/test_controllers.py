"""run_rollout drives the simulated arm with anything that has the Controller protocol's members."""

from __future__ import annotations

import numpy as np
from sim_fixtures import joint_path_reference

from lerobot_xekbc.kinematics.cards import RobotCard, load_card
from lerobot_xekbc.sim.controllers import Controller, ReplayController
from lerobot_xekbc.sim.reference import Reference
from lerobot_xekbc.sim.rollout import run_rollout
from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

STEPS = 24


def _reference(card: RobotCard) -> Reference:
    """A short sweep of every joint from the card's home pose, inside the limits."""
    home = np.asarray(card.home, float)
    ramp = np.linspace(0.0, 0.2, STEPS + 1)[:, None] * np.ones(card.model.dof)
    return joint_path_reference(card, np.clip(home + ramp, card.model.lower, card.model.upper))


class Recorder:
    """Not one of the package's controllers: the reference's actions, noting every call."""

    name = "recorder"

    def __init__(self, reference: Reference) -> None:
        self.actions = reference.actions
        self.steps: list[int] = []
        self.resets = 0

    def check_robot(self, card: RobotCard) -> None:
        """Nothing to refuse."""

    def reset(self) -> None:
        self.resets += 1
        self.steps.clear()

    def __call__(self, step: int, q: np.ndarray) -> np.ndarray:
        self.steps.append(step)
        return self.actions[step]


def test_any_object_with_the_protocol_drives_a_rollout_like_the_replay() -> None:
    card = load_card("nao")
    reference = _reference(card)
    recorder: Controller = Recorder(reference)
    with ArmSimulation(card, SimParams(fps=reference.fps)) as sim:
        mine = run_rollout(sim, reference, recorder, progress=False)
    with ArmSimulation(card, SimParams(fps=reference.fps)) as sim:
        replay = run_rollout(sim, reference, ReplayController(reference), progress=False)
    assert recorder.resets == 1 and recorder.steps == list(range(STEPS))
    assert mine.controller == "recorder" and replay.controller == "replay"
    assert mine.q.shape == (STEPS + 1, card.model.dof)
    np.testing.assert_array_equal(mine.q, replay.q)
    np.testing.assert_array_equal(mine.targets, replay.targets)
    assert np.abs(mine.q[-1] - mine.q[0]).max() > 0.05  # the arm moved along the sweep
