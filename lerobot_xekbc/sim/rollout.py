"""Closed-loop rollouts in the simulator: any ``Controller`` driven from an episode's first state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.sim.controllers import Controller
from lerobot_xekbc.sim.reference import Reference
from lerobot_xekbc.sim.simulation import ArmSimulation

PROGRESS_MIN_STEPS = 90


@dataclass(frozen=True)
class Rollout:
    """What the simulated robot did: T + 1 joint states (frame 0 = the episode's first) and T targets."""

    q: np.ndarray
    targets: np.ndarray
    positions: np.ndarray
    peak_speed: np.ndarray
    fps: float
    controller: str

    @property
    def steps(self) -> int:
        """Control steps taken."""
        return len(self.targets)


def run_rollout(
    sim: ArmSimulation,
    reference: Reference,
    controller: Controller,
    progress: bool = True,
) -> Rollout:
    """Start at the episode's first state and send the controller's targets for the episode's length."""
    from tqdm import tqdm

    q = sim.reset(reference.states[0])
    controller.reset()
    states, targets = [q], []
    steps = range(reference.steps)
    bar = tqdm(
        steps,
        desc=f"{sim.card.name} rollout",
        unit="step",
        leave=False,
        disable=not progress or reference.steps < PROGRESS_MIN_STEPS,
    )
    for step in bar:
        target = np.asarray(controller(step, q), dtype=float).reshape(-1)
        targets.append(sim.model.clip(target))
        q = sim.step(target)
        states.append(q)
    states_array = np.array(states)
    positions = np.array([sim.model.fk(s).position for s in states_array])
    return Rollout(
        q=states_array,
        targets=np.array(targets),
        positions=positions,
        peak_speed=sim.peak_speed.copy(),
        fps=sim.params.fps,
        controller=controller.name,
    )
