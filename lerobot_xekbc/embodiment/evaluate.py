"""Embodiment-gap evaluation (phase d): energy per frame for the human and every robot motion, the
ranking of robots, and the choice of the lowest-energy reconstruction per robot."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_xekbc.embodiment.calibration import HumanCalibration
from lerobot_xekbc.embodiment.config import ABLATIONS
from lerobot_xekbc.embodiment.features import EmbodimentMotion, robot_features, state_action
from lerobot_xekbc.embodiment.model import EmbodimentModel
from lerobot_xekbc.kinematics.cards import RobotCard

HUMAN = "human"
STILL_RUN = 5  # frames: a run at least this long without motion is held, frozen or padded
STILL_TOLERANCE = 1e-6  # largest joint-angle (rad) and normalised-position step of a frame that does not move


def still_frames(
    motion: EmbodimentMotion, run: int = STILL_RUN, tolerance: float = STILL_TOLERANCE
) -> np.ndarray:
    """(T,) True on frames inside a run of at least ``run`` frames in which neither the joint angles
    nor the tip moves (a capture that froze, a held pose, padding): they are reported and left out
    of mean energies, which they would otherwise dominate."""
    frames = motion.num_frames
    if frames < 2:
        return np.zeros(frames, dtype=bool)
    steps = np.maximum(
        np.abs(np.diff(motion.Q.reshape(frames, -1), axis=0)).max(axis=1),
        np.abs(np.diff(motion.positions, axis=0)).max(axis=1),
    )
    moving = np.concatenate(([True], steps > tolerance))  # frame t moved since t - 1
    still = np.zeros(frames, dtype=bool)
    start = None
    for t in range(frames + 1):
        if t < frames and not moving[t]:
            start = t - 1 if start is None else start  # the frame it stopped at is still too
        else:
            if start is not None and t - start >= run:
                still[start:t] = True
            start = None
    return still


def motion_energy(model: EmbodimentModel, motion: EmbodimentMotion, ablation: str = "full") -> np.ndarray:
    """Energy per frame (T,), NaN at the first and last frame (they lack a neighbour)."""
    states, actions = state_action(motion)
    energy = np.full(motion.num_frames, np.nan)
    energy[1:-1] = model.frame_energy(states, actions, ablation)
    return energy


def robot_energy(
    model: EmbodimentModel, card: RobotCard, q: np.ndarray, fps: float = 30.0, ablation: str = "full"
) -> np.ndarray:
    """Energy per frame (T,) of a robot's joint trajectory q (T, dof), e.g. a dataset episode or a rollout."""
    return motion_energy(model, robot_features(card, q, model.config.max_units, fps), ablation)


@dataclass(frozen=True)
class EnergyTrace:
    """One embodiment and method over one demo: per-frame energy for the full model and each ablation."""

    embodiment: str
    method: str
    demo: str
    fps: float
    energy: dict[str, np.ndarray]  # ablation -> (T,)
    still: np.ndarray | None = None  # (T,) frames that do not move (see still_frames)
    counted: np.ndarray | None = None  # (T,) frames means may use (None: all); the held-out ones

    def kept(self, ablation: str = "full") -> np.ndarray:
        """(T,) the frames that count: finite, moving, and among ``counted``."""
        keep = np.isfinite(self.energy[ablation])
        if self.still is not None:
            keep &= ~self.still
        if self.counted is not None:
            keep &= self.counted
        return keep

    def scored(self, ablation: str = "full") -> np.ndarray:
        """Energies of the frames that count."""
        return self.energy[ablation][self.kept(ablation)]

    def mean(self, ablation: str = "full") -> float:
        return float(self.scored(ablation).mean())

    @property
    def still_count(self) -> int:
        return 0 if self.still is None else int(self.still.sum())


@dataclass
class GapEvaluation:
    """Every trace of one evaluation, and what follows from them."""

    traces: list[EnergyTrace] = field(default_factory=list)
    calibration: HumanCalibration | None = None  # set once the held-out human frames are scored

    def calibrate(self) -> HumanCalibration:
        """The human-likeness scale from the human's scored (held-out) frames."""
        self.calibration = HumanCalibration.from_energies(self.pooled(HUMAN, HUMAN))
        return self.calibration

    def human_percentile(self, embodiment: str, method: str, ablation: str = "full") -> float:
        """Median percentile rank of the motion's frames among the held-out human frames (see
        :mod:`lerobot_xekbc.embodiment.calibration`); NaN before :meth:`calibrate`."""
        if self.calibration is None:
            return float("nan")
        if ablation != "full":
            human = HumanCalibration.from_energies(self.pooled(HUMAN, HUMAN, ablation))
            return human.percentile(self.pooled(embodiment, method, ablation))
        return self.calibration.percentile(self.pooled(embodiment, method, ablation))

    def add(
        self,
        model: EmbodimentModel,
        motion: EmbodimentMotion,
        embodiment: str,
        method: str,
        demo: str,
        scored: np.ndarray | None = None,
    ) -> EnergyTrace:
        """Score every frame of ``motion``; with ``scored`` (T,) only those frames count in means
        and percentiles (the held-out frames: the model trained on the others, or on the human
        frames a reconstruction was made from)."""
        energy = {a: motion_energy(model, motion, a) for a in ABLATIONS}
        trace = EnergyTrace(embodiment, method, demo, motion.fps, energy, still_frames(motion), scored)
        self.traces.append(trace)
        return trace

    @property
    def embodiments(self) -> list[str]:
        return list(dict.fromkeys(t.embodiment for t in self.traces))

    def methods(self, embodiment: str) -> list[str]:
        return list(dict.fromkeys(t.method for t in self.traces if t.embodiment == embodiment))

    def select(self, embodiment: str, method: str) -> list[EnergyTrace]:
        return [t for t in self.traces if t.embodiment == embodiment and t.method == method]

    def pooled(self, embodiment: str, method: str, ablation: str = "full") -> np.ndarray:
        """Per-frame energies of one embodiment and method over all demos, finite and moving."""
        return np.concatenate([t.scored(ablation) for t in self.select(embodiment, method)])

    def still_count(self, embodiment: str, method: str) -> int:
        """Frames of one embodiment and method left out of its means because they do not move."""
        return sum(t.still_count for t in self.select(embodiment, method))

    def mean(self, embodiment: str, method: str, ablation: str = "full") -> float:
        return float(self.pooled(embodiment, method, ablation).mean())

    def human_mean(self, ablation: str = "full") -> float:
        return self.mean(HUMAN, HUMAN, ablation)

    def robots(self) -> list[str]:
        return [e for e in self.embodiments if e != HUMAN]

    def selection(self) -> dict[str, str]:
        """Phase d: per robot, the reconstruction with the lowest mean energy under the full model."""
        return {r: min(self.methods(r), key=lambda m: self.mean(r, m)) for r in self.robots()}

    def ranking(self, method: str | None = None) -> list[str]:
        """Robots from the smallest embodiment gap to the largest, for one method (default: each
        robot's selected reconstruction)."""
        chosen = self.selection()

        def energy(robot: str) -> float:
            name = method or chosen[robot]
            return (
                self.mean(robot, name) if name in self.methods(robot) else np.inf
            )  # robots without it rank last

        return sorted(self.robots(), key=energy)
