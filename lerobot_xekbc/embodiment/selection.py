"""Phase d over a continuum: the retargeting balance swept per robot and the most human-like motion chosen.

The paper's phase d turns the demonstration into several candidate motions for the robot and keeps
the one the human embodiment model finds closest to the demonstrator. Here the candidates are the
two ends of the trade-off between the end-effector pose and the human's joint angles, IK (pose only)
and JAM (the joint angles copied), the default IMK, and the trajectory IMK at each joint weight of a
grid (``TrajectoryIMKParams.joint_weight``, with ``joint_weight_doublings`` 0 so that each candidate
is solved at exactly its weight). Each candidate is scored by a :class:`MotionScorer`; the human
embodiment model's (:class:`EnergyScorer`) is its calibrated score, the human percentile over the
held-out frames (mean over a seed ensemble). The chosen candidate has the lowest percentile, ties
(every non-human motion can sit at 100) broken by the lower mean energy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lerobot_xekbc.demonstration import Demonstration
from lerobot_xekbc.embodiment.calibration import HumanCalibration, HumanSplit
from lerobot_xekbc.embodiment.config import EmbodimentConfig
from lerobot_xekbc.embodiment.evaluate import HUMAN, motion_energy, still_frames
from lerobot_xekbc.embodiment.features import human_features, robot_features
from lerobot_xekbc.embodiment.model import EmbodimentModel
from lerobot_xekbc.embodiment.train import train_embodiment_model
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.kinematics.cards import RobotCard
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.retarget.retarget import RetargetParams, retarget

DEFAULT_JOINT_WEIGHTS = tuple(float(f"{w:.3g}") for w in np.logspace(-3, -1, 7))
"""The trajectory IMK joint weights swept by default: 0.001 .. 0.1, seven points per two decades."""


@dataclass(frozen=True)
class Trajectory:
    """One robot joint trajectory to score, and the frames that count (None: all)."""

    q: np.ndarray  # (T, dof)
    fps: float
    counted: np.ndarray | None = None  # (T,) bool


@dataclass(frozen=True)
class CandidateScore:
    """A candidate motion's calibrated score (human percentile) and mean energy, with their spread
    (std over the scorer's models; 0 for one model)."""

    percentile: float
    energy: float
    percentile_std: float = 0.0
    energy_std: float = 0.0

    def key(self) -> tuple[float, float]:
        """The order of preference: lower percentile first, then lower mean energy (NaN last)."""
        return (_finite_or_inf(self.percentile), _finite_or_inf(self.energy))


def _finite_or_inf(value: float) -> float:
    return value if np.isfinite(value) else np.inf


class MotionScorer(Protocol):
    """Anything that scores a robot's joint trajectories (lower = more human-like)."""

    def __call__(self, card: RobotCard, trajectories: Sequence[Trajectory]) -> CandidateScore: ...


@dataclass(frozen=True)
class EnergyScorer:
    """The human embodiment model's calibrated score, averaged over the models of a seed ensemble."""

    models: tuple[EmbodimentModel, ...]
    calibrations: tuple[HumanCalibration, ...]

    @classmethod
    def calibrated(
        cls,
        models: Sequence[EmbodimentModel],
        demos: Sequence[Demonstration],
        split: HumanSplit = HumanSplit(),
    ) -> EnergyScorer:
        """Each model calibrated on the held-out (and moving) frames of the demonstrators."""
        calibrations = []
        for model in models:
            energies = []
            for demo in demos:
                human = human_features(demo.motion, model.config.max_units, demo.sequence.fps, HUMAN)
                counted = split.scored(human.num_frames, human.fps)
                energies.append(_kept(motion_energy(model, human), still_frames(human), counted))
            calibrations.append(HumanCalibration.from_energies(np.concatenate(energies)))
        return cls(tuple(models), tuple(calibrations))

    def __call__(self, card: RobotCard, trajectories: Sequence[Trajectory]) -> CandidateScore:
        percentiles, energies = [], []
        for model, calibration in zip(self.models, self.calibrations, strict=True):
            kept = []
            for t in trajectories:
                motion = robot_features(card, t.q, model.config.max_units, t.fps)
                counted = t.counted if t.counted is not None and len(t.counted) == len(t.q) else None
                kept.append(_kept(motion_energy(model, motion), still_frames(motion), counted))
            pooled = np.concatenate(kept)
            percentiles.append(calibration.percentile(pooled))
            energies.append(float(pooled.mean()) if pooled.size else float("nan"))
        spread = len(self.models) > 1
        return CandidateScore(
            float(np.mean(percentiles)),
            float(np.mean(energies)),
            float(np.std(percentiles, ddof=1)) if spread else 0.0,
            float(np.std(energies, ddof=1)) if spread else 0.0,
        )


def _kept(energy: np.ndarray, still: np.ndarray, counted: np.ndarray | None) -> np.ndarray:
    keep = np.isfinite(energy) & ~still
    if counted is not None:
        keep &= counted
    return energy[keep]


def train_human_models(
    demos: Sequence[Demonstration],
    config: EmbodimentConfig = EmbodimentConfig(),
    seeds: int = 1,
    split: HumanSplit = HumanSplit(),
    progress: bool = False,
) -> list[EmbodimentModel]:
    """Human embodiment models trained, as ``xekbc gap`` trains them, on the demonstrators' frames
    outside the held-out blocks, with seeds ``config.seed``, ``config.seed + 1``, ..."""
    training = [
        part
        for d in demos
        for part in split.parts(human_features(d.motion, config.max_units, d.sequence.fps, HUMAN))[0]
    ]
    return [
        train_embodiment_model(training, dataclasses.replace(config, seed=config.seed + k), progress)[0]
        for k in range(seeds)
    ]


@dataclass(frozen=True)
class Candidate:
    """One point of the sweep: its label, the retargeting that made it, which motion of it, its score."""

    label: str  # "IK", "JAM", "IMK" (the default) or "w=0.01"
    method: str  # "ik", "jam" or "imk": which reconstruction of ``results`` the candidate is
    joint_weight: float | None  # the swept joint weight; the default IMK's own; None for IK and JAM
    params: RetargetParams
    results: tuple[RetargetResult, ...]  # one per demonstration
    score: CandidateScore

    def to_dict(self) -> dict:
        return {
            "label": self.label,
            "method": self.method,
            "joint_weight": self.joint_weight,
            "joint_weight_doublings": self.params.trajectory.joint_weight_doublings,
            **dataclasses.asdict(self.score),
        }


@dataclass(frozen=True)
class BalanceSweep:
    """Every candidate of one robot and the chosen one."""

    robot: str
    candidates: tuple[Candidate, ...]
    chosen: int

    @property
    def choice(self) -> Candidate:
        return self.candidates[self.chosen]

    def labelled(self, label: str) -> Candidate:
        return next(c for c in self.candidates if c.label == label)

    def swept(self) -> list[Candidate]:
        """The grid's candidates in the order of their joint weight."""
        return sorted((c for c in self.candidates if c.label.startswith("w=")), key=lambda c: c.joint_weight)

    def to_dict(self) -> dict:
        return {
            "robot": self.robot,
            "chosen": self.choice.to_dict(),
            "rule": "lowest human percentile, then lowest mean energy",
            "candidates": [c.to_dict() for c in self.candidates],
        }


def sweep_params(params: RetargetParams, joint_weight: float) -> RetargetParams:
    """``params`` with the trajectory IMK solved at exactly ``joint_weight`` (no doubling)."""
    trajectory = dataclasses.replace(params.trajectory, joint_weight=joint_weight, joint_weight_doublings=0)
    return dataclasses.replace(params, trajectory=trajectory)


def sweep_balance(
    demos: Sequence[Demonstration],
    card: RobotCard,
    scorer: MotionScorer,
    params: RetargetParams = RetargetParams(),
    joint_weights: Sequence[float] = DEFAULT_JOINT_WEIGHTS,
    split: HumanSplit = HumanSplit(),
    base: Sequence[RetargetResult] | None = None,
) -> BalanceSweep:
    """IK, JAM, the default IMK and the trajectory IMK at every joint weight, scored on the held-out
    frames of each demonstration; the most human-like chosen. ``base``: the demos' retargeting with
    ``params`` when already done."""
    if params.solver != "trajectory":
        raise XekbcError(
            "the energy-guided selection sweeps the trajectory IMK's joint_weight; "
            f"it does not run with the '{params.solver}' IMK solver"
        )
    if not demos:
        raise XekbcError("the energy-guided selection needs at least one demonstration")
    weights = sorted({float(w) for w in joint_weights})
    if not weights or any(not np.isfinite(w) or w <= 0 for w in weights):
        raise XekbcError(f"joint weights must be positive numbers, not {list(joint_weights)}")
    base = tuple(base) if base is not None else tuple(retarget(d, card, params) for d in demos)
    counted = [split.scored(d.motion.num_frames, d.sequence.fps) for d in demos]

    def scored(results: tuple[RetargetResult, ...], method: str) -> CandidateScore:
        trajectories = [
            Trajectory(r.method(method).q, r.fps, held) for r, held in zip(results, counted, strict=True)
        ]
        return scorer(card, trajectories)

    candidates = [
        Candidate("IK", "ik", None, params, base, scored(base, "ik")),
        Candidate("JAM", "jam", None, params, base, scored(base, "jam")),
        Candidate("IMK", "imk", params.trajectory.joint_weight, params, base, scored(base, "imk")),
    ]
    for weight in weights:
        swept = sweep_params(params, weight)
        results = tuple(retarget(d, card, swept) for d in demos)
        candidates.append(Candidate(f"w={weight:g}", "imk", weight, swept, results, scored(results, "imk")))
    chosen = min(range(len(candidates)), key=lambda i: candidates[i].score.key())
    return BalanceSweep(card.name, tuple(candidates), chosen)


def sweep_table(sweeps: Sequence[BalanceSweep]) -> str:
    """The curve of every robot as a markdown table, the chosen point marked."""
    lines = [
        "| robot | candidate | joint weight | human percentile | mean energy | chosen |",
        "|---|---|---:|---:|---:|---|",
    ]
    for sweep in sweeps:
        for c in sweep.candidates:
            s = c.score
            pct = f"{s.percentile:.0f}" + (f" ± {s.percentile_std:.0f}" if s.percentile_std else "")
            energy = f"{s.energy:.2f}" + (f" ± {s.energy_std:.2f}" if s.energy_std else "")
            weight = "-" if c.joint_weight is None else f"{c.joint_weight:g}"
            mark = "yes" if c is sweep.choice else ""
            lines.append(f"| {sweep.robot} | {c.label} | {weight} | {pct} | {energy} | {mark} |")
    return "\n".join(lines) + "\n"
