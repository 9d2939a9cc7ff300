"""``sim-eval``: roll a checkpoint (or the dataset's own actions) out in PyBullet and write every result."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_xekbc.datasets import PROVENANCE_FILE
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.card_collision import collision_model
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.kinematics.guard import DEFAULT_MARGIN_M
from lerobot_xekbc.outputs import write_json, write_with
from lerobot_xekbc.sim.checkpoint import check_policy_rate, read_checkpoint
from lerobot_xekbc.sim.controllers import Controller, PolicyController, ReplayController
from lerobot_xekbc.sim.figures import plot_ee_paths, plot_energy
from lerobot_xekbc.sim.metrics import evaluation_steps, reference_positions, rollout_metrics
from lerobot_xekbc.sim.reference import load_reference
from lerobot_xekbc.sim.rollout import Rollout, run_rollout
from lerobot_xekbc.sim.simulation import ArmSimulation, SimParams

DEFAULT_TOLERANCE_M = 0.03


@dataclass(frozen=True)
class SimEvalOptions:
    """What ``sim-eval`` runs and writes."""

    episode: int = 0
    substeps: int = 8
    position_gain: float = 0.3
    tolerance_m: float = DEFAULT_TOLERANCE_M
    seed: int = 0
    device: str = "cpu"
    embodiment_model: Path | None = None
    robot: str | Path | None = None  # robot card name or .toml path (default: the one the dataset names)
    zero_shot: bool = False  # drive a robot outside a cross-embodiment policy's set (PolicyController)
    record: bool = True
    snapshots: bool = True
    progress: bool = True
    collision_guard: bool = True  # pass every target through the card's CollisionGuard
    collision_margin_m: float = DEFAULT_MARGIN_M  # the clearance the guard keeps


@dataclass
class SimEvalReport:
    """The metrics and the files written."""

    metrics: dict
    rollout: Rollout
    files: list[Path] = field(default_factory=list)


def _dataset_root(policy: Path | None, dataset: Path | None) -> Path:
    if dataset is not None:
        return dataset
    if policy is not None:
        info = read_checkpoint(policy)
        if info.robots:
            raise XekbcError(
                f"{policy}: a policy trained on {info.describe()}; pass --dataset ROOT of the robot it "
                "should drive (its own dataset, e.g. built from the same demonstrations without --merge)"
            )
        root = info.dataset_root
        if root is not None:
            return root
        raise XekbcError(
            f"{policy}: train_config.json names no dataset found on this machine; pass --dataset ROOT"
        )
    raise XekbcError("pass --dataset ROOT (and --policy CKPT, or --replay)")


def sim_eval(
    policy: Path | None, dataset: Path | None, out: Path, options: SimEvalOptions = SimEvalOptions()
) -> SimEvalReport:
    """Roll ``policy`` (None = replay the episode's actions) out on the dataset's robot; write results to ``out``."""
    root = _dataset_root(policy, dataset)
    reference = load_reference(root, options.episode)
    if options.robot is None and reference.robot is None:
        raise XekbcError(
            f"{root / PROVENANCE_FILE}: not found; pass --robot CARD or use a dataset built by xekbc"
        )
    try:
        card = load_card(options.robot if options.robot is not None else reference.robot)
    except XekbcError as error:
        if options.robot is not None:
            raise
        raise XekbcError(
            f"{root}: the dataset was built for robot '{reference.robot}', which is not a bundled robot card; "
            f"pass --robot CARD.toml ({error})"
        ) from None
    if tuple(card.model.joint_names) != tuple(reference.joint_names):
        raise XekbcError(
            f"{root}: dataset joints {list(reference.joint_names)} are not robot '{card.name}' joints "
            f"{list(card.model.joint_names)}"
        )
    controller: Controller = (
        ReplayController(reference)
        if policy is None
        else PolicyController(
            policy, options.device, reference.task, options.seed, root if options.zero_shot else None
        )
    )
    controller.check_robot(card)
    if isinstance(controller, PolicyController):
        check_policy_rate(
            controller.info, reference.fps, f"{root}: the reference (episode {options.episode})"
        )
    params = SimParams(
        fps=reference.fps, substeps=options.substeps, position_gain=options.position_gain, seed=options.seed
    )
    out.mkdir(parents=True, exist_ok=True)
    with ArmSimulation(card, params) as sim:
        rollout = run_rollout(
            sim,
            reference,
            controller,
            progress=options.progress,
            steps=evaluation_steps(reference.steps),
            guard=options.collision_guard,
            margin=options.collision_margin_m,
        )
        ref_path = reference_positions(reference, card.model)
        metrics = rollout_metrics(rollout, reference, card.model, options.tolerance_m, collision_model(card))
        if rollout.guarded is not None:
            metrics["collision_margin_m"] = options.collision_margin_m
        metrics["dataset"] = str(root)
        metrics["dataset_units"] = reference.units.label if reference.units is not None else "radians"
        files = [plot_ee_paths(card.name, rollout.positions, ref_path, metrics, out / "ee_trajectory.png")]
        if options.snapshots:
            from lerobot_xekbc.sim.snapshots import render_snapshots

            files.append(render_snapshots(sim, rollout, ref_path, out / "snapshots.png"))
    energy = reference_energy = None
    if options.embodiment_model is not None:
        from lerobot_xekbc.sim.energy import trajectory_energies

        energy, reference_energy = trajectory_energies(
            options.embodiment_model, card, [rollout.q, reference.q], rollout.fps
        )
        metrics |= {
            "energy_mean": float(np.nanmean(energy)),
            "energy_max": float(np.nanmax(energy)),
            "reference_energy_mean": float(np.nanmean(reference_energy)),
            "embodiment_model": str(options.embodiment_model),
        }
        files.append(plot_energy(card.name, energy, rollout.fps, out / "energy.png", reference_energy))
    if options.record:
        from lerobot_xekbc.sim.recording import record_rollout

        files.append(
            record_rollout(out / "sim_eval.rrd", card.model, rollout, ref_path, energy, reference_energy)
        )
    arrays = {
        "q": rollout.q,
        "targets": rollout.targets,
        **({"commanded_targets": rollout.commanded} if rollout.commanded is not None else {}),
        **({"guarded": rollout.guarded} if rollout.guarded is not None else {}),
        "positions": rollout.positions,
        "reference_q": reference.q,
        "reference_positions": ref_path,
        **({"observations": rollout.observations} if rollout.observations is not None else {}),
        **({"actions": rollout.actions} if rollout.actions is not None else {}),
        **({"energy": energy} if energy is not None else {}),
    }
    files.append(write_with(out / "rollout.npz", lambda tmp: np.savez(tmp, **arrays)))
    files.insert(0, write_json(out / "metrics.json", metrics))
    return SimEvalReport(metrics=metrics, rollout=rollout, files=files)
