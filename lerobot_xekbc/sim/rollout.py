"""Closed-loop rollouts in the simulator: any ``Controller`` driven from an episode's first state.

A controller reads and answers in the dataset's units (``observation.state`` / ``action``: rad for
URDF angles, an SO-101 dataset's degrees and gripper); ``UnitsBoundary`` converts between them and
the simulated chain's angles, once per step. Each target then passes the card's ``CollisionGuard``
(on by default), which keeps it inside the joint limits, out of the floor and of the robot itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M, CollisionGuard, card_guard
from lerobot_xekbc.sim.boundary import UnitsBoundary
from lerobot_xekbc.sim.controllers import Controller
from lerobot_xekbc.sim.reference import Reference
from lerobot_xekbc.sim.simulation import ArmSimulation

PROGRESS_MIN_STEPS = 90


@dataclass(frozen=True)
class Rollout:
    """What the simulated robot did: T + 1 joint states (frame 0 = the episode's first) and T targets
    sent (chain angles, rad), and the same as the controller saw and sent them (the dataset's units);
    the targets as commanded (clipped to the limits, before the collision guard) and which of them
    the guard changed."""

    q: np.ndarray
    targets: np.ndarray
    positions: np.ndarray
    peak_speed: np.ndarray
    fps: float
    controller: str
    observations: np.ndarray | None = None  # (T + 1, entries) observation.state in the dataset's units
    actions: np.ndarray | None = None  # (T, entries) the controller's actions, the dataset's units
    commanded: np.ndarray | None = None  # (T, dof) targets before the guard (rad); None: as sent
    guarded: np.ndarray | None = None  # (T,) bool: the guard changed the target; None: no guard

    @property
    def steps(self) -> int:
        """Control steps taken."""
        return len(self.targets)


def run_rollout(
    sim: ArmSimulation,
    reference: Reference,
    controller: Controller,
    progress: bool = True,
    steps: int | None = None,
    guard: CollisionGuard | bool = True,
    margin: float = DEFAULT_MARGIN_M,
) -> Rollout:
    """Start at the episode's first state and send the controller's targets for ``steps`` control
    steps (default: the episode's length), each through ``guard`` (True: the card's, keeping
    ``margin``; False: as commanded). A target a policy's post-processor already guarded with the
    same card and margin (``xekbc_collision_guard``) passes this guard bit for bit."""
    from tqdm import tqdm

    if guard is True:
        guard = card_guard(sim.card, margin, sim.params.fps) or False
    boundary = UnitsBoundary(reference.units)
    boundary.reset(reference.observed_states[0])
    q = sim.reset(reference.states[0])
    controller.reset()
    states, targets, commanded, guarded = [q], [], [], []
    observations, actions = [boundary.observe(q)], []
    count = reference.steps if steps is None else steps
    bar = tqdm(
        range(count),
        desc=f"{sim.card.name} rollout",
        unit="step",
        leave=False,
        disable=not progress or count < PROGRESS_MIN_STEPS,
    )
    for step in bar:
        action = np.asarray(controller(step, observations[-1]), dtype=float).reshape(-1)
        actions.append(action)
        target = sim.model.clip(boundary.command(action))
        commanded.append(target)
        if guard:  # a target of another size or not finite passes unchanged, for sim.step to refuse
            checked = guard(q, target)
            target = checked.q
            guarded.append(checked.changed)
        targets.append(target)
        q = sim.step(target)
        states.append(q)
        observations.append(boundary.observe(q))
    states_array = np.array(states)
    positions = np.array([sim.model.fk(s).position for s in states_array])
    return Rollout(
        q=states_array,
        targets=np.array(targets),
        positions=positions,
        peak_speed=sim.peak_speed.copy(),
        fps=sim.params.fps,
        controller=controller.name,
        observations=np.array(observations),
        actions=np.array(actions),
        commanded=np.array(commanded).reshape(len(commanded), sim.model.dof),
        guarded=np.array(guarded, dtype=bool) if guard else None,
    )
