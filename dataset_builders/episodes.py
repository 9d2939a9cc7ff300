"""One demonstration (or one segment of it) retargeted to one robot: the arrays of an episode.

This is the unit of work that runs in a worker process; it takes and returns plain values. A
bimanual job retargets both of the demonstrator's arms (the left through the mirrored body) to
every robot, the capture read, gap-filled and smoothed once, and returns one output per arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_xekbc.demonstration import Demonstration, DemonstrationOptions, prepare_arms
from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.kinematics.cards import load_card
from lerobot_xekbc.kinematics.hand_aperture import gripper_opening
from lerobot_xekbc.kinematics.lerobot_spec import BIMANUAL_ARMS
from lerobot_xekbc.retarget.result import RetargetResult
from lerobot_xekbc.retarget.retarget import RetargetParams, retarget
from lerobot_xekbc.skeleton import load_demo
from lerobot_xekbc.skeleton.resample import resample

MIN_EPISODE_FRAMES = 3  # a state, its action, and one more frame for the first velocity


@dataclass(frozen=True)
class EpisodeJob:
    """What to convert: a demo, the robots, the time base and the segments (seconds)."""

    demo: str
    robots: tuple[str, ...]
    fps: float | None
    segments: tuple[tuple[float, float], ...]
    demo_options: DemonstrationOptions
    params: RetargetParams
    bimanual: bool = False  # both arms (left then right); otherwise demo_options.arm

    @property
    def arms(self) -> tuple[str, ...]:
        """The demonstrator's arms to retarget, in LeRobot's bimanual order."""
        return BIMANUAL_ARMS if self.bimanual else (self.demo_options.arm,)


@dataclass
class EpisodeOutput:
    """The retargeting result of every (segment, robot) of one demo, with the demo's provenance."""

    demo: str
    fps: float
    results: dict[str, list] = field(default_factory=dict)  # robot -> [RetargetResult per segment]
    provenance: dict = field(default_factory=dict)
    segment_frames: list[tuple[int, int]] = field(default_factory=list)
    # per segment: the demonstrator's hand opening (0 closed .. 1 open) per frame, None without hand keypoints
    openings: list[np.ndarray | None] = field(default_factory=list)

    arm: str = "right"  # the demonstrator's arm; "both" for a pair, whose arms are in ``arms``
    arms: dict[str, EpisodeOutput] = field(default_factory=dict)  # left, right: one output per arm

    def opening(self, segment: int) -> np.ndarray | None:
        """The hand opening of one segment (None without hand keypoints)."""
        return self.openings[segment] if segment < len(self.openings) else None

    def by_arm(self) -> dict[str, EpisodeOutput]:
        """Each arm's output: the arms of a pair, else this output under its own arm."""
        return dict(self.arms) if self.arms else {self.arm: self}


def convert(job: EpisodeJob) -> EpisodeOutput:
    """Read, (resample,) prepare and retarget one demo to every robot of the job."""
    raw = load_demo(
        job.demo,
        format=job.demo_options.format,
        max_gap_frames=job.demo_options.max_gap_frames,
        **job.demo_options.reader_options,
    )
    if job.fps:
        raw = resample(raw, job.fps)
    demos = prepare_arms(raw, job.demo_options, job.arms, job.demo)
    spans = _spans(job, raw.fps, next(iter(demos.values())).motion.num_frames)
    outputs = {arm: _retargeted(demo, job, raw.fps, spans) for arm, demo in demos.items()}
    if not job.bimanual:
        return outputs[job.demo_options.arm]
    return EpisodeOutput(
        demo=job.demo,
        fps=raw.fps,
        provenance=pair_provenance(outputs),
        segment_frames=spans,
        arm="both",
        arms=outputs,
    )


def _spans(job: EpisodeJob, fps: float, frames: int) -> list[tuple[int, int]]:
    """The frame ranges of the job's episodes: the whole demo, or each segment."""
    if frames < MIN_EPISODE_FRAMES:
        raise DemoFormatError(
            f"{job.demo}: {frames} frame(s); an episode needs at least {MIN_EPISODE_FRAMES} "
            "(a state, its action from the next frame, and a previous frame for its velocity)"
        )
    spans = [(0, frames)]
    if job.segments:
        spans = []
        for start_s, stop_s in job.segments:
            start, stop = int(round(start_s * fps)), min(int(round(stop_s * fps)), frames)
            if stop - start < 3:
                raise DemoFormatError(
                    f"{job.demo}: segment {start_s:g}-{stop_s:g} s has fewer than 3 frames of {frames}"
                )
            spans.append((start, stop))
    return spans


def _retargeted(
    demo: Demonstration, job: EpisodeJob, fps: float, spans: list[tuple[int, int]]
) -> EpisodeOutput:
    """One arm's episodes retargeted to every robot of the job."""
    out = EpisodeOutput(
        demo=job.demo,
        fps=fps,
        segment_frames=spans,
        provenance=provenance(demo, spans),
        openings=_openings(demo, spans),
        arm=demo.arm,
    )
    for robot in job.robots:  # card names or .toml paths; results are keyed by card name
        card = load_card(robot)
        out.results[card.name] = [retarget(_sliced(demo.motion, a, b), card, job.params) for a, b in spans]
    return out


def pair_provenance(outputs: dict[str, EpisodeOutput]) -> dict:
    """The provenance of a pair of arms' episodes: the demo's, with each arm's fit under ``arms``."""
    first = next(iter(outputs.values())).provenance
    shared = {key: first[key] for key in ("demo", "source", "segments_frames")}
    per_arm = ("arm", "human_arm", "fit_notes", "hand")
    return shared | {
        "arm": "both",
        "arms": {arm: {k: o.provenance[k] for k in per_arm} for arm, o in outputs.items()},
    }


def _openings(demo: Demonstration, spans: list[tuple[int, int]]) -> list[np.ndarray | None]:
    """The hand opening of each span (a gripper's source), None for a capture without hand keypoints."""
    opening = gripper_opening(demo.sequence)
    return [None if opening is None else opening[a:b] for a, b in spans]


def provenance(demo: Demonstration, spans: list[tuple[int, int]]) -> dict:
    """Where an episode's frames came from: file, reader notes, arm, arm fit, frame ranges."""
    return {
        "demo": str(Path(demo.path)),
        "arm": demo.arm,
        "source": demo.sequence.source.to_dict(),
        "human_arm": {
            "upper_arm_m": demo.motion.spec.upper_arm,
            "forearm_m": demo.motion.spec.forearm,
            "dof": demo.motion.spec.dof,
        },
        "fit_notes": list(demo.motion.notes),
        "segments_frames": [list(s) for s in spans],
        "hand": f"{demo.arm}-hand keypoints (thumb-index aperture)"
        if gripper_opening(demo.sequence) is not None
        else "none",
    }


def from_results(demo: Demonstration, results: dict[str, RetargetResult]) -> EpisodeOutput:
    """An episode output from retargeting already done on the whole demo (one episode per robot)."""
    spans = [(0, demo.motion.num_frames)]
    return EpisodeOutput(
        demo.path,
        demo.motion.fps,
        {r: [res] for r, res in results.items()},
        provenance(demo, spans),
        spans,
        _openings(demo, spans),
        demo.arm,
    )


def pair_from_results(
    demos: dict[str, Demonstration], results: dict[str, dict[str, RetargetResult]]
) -> EpisodeOutput:
    """A pair of arms' episode from retargeting already done: ``results[arm][robot]`` per arm."""
    outputs = {arm: from_results(demos[arm], results[arm]) for arm in BIMANUAL_ARMS}
    first = outputs[BIMANUAL_ARMS[0]]
    return EpisodeOutput(
        first.demo,
        first.fps,
        provenance=pair_provenance(outputs),
        segment_frames=first.segment_frames,
        arm="both",
        arms=outputs,
    )


def _sliced(motion, start: int, stop: int):  # noqa: ANN001, ANN202
    """The human motion restricted to frames start..stop-1."""
    import dataclasses

    arrays = {
        f.name: getattr(motion, f.name)[start:stop]
        for f in dataclasses.fields(motion)
        if isinstance(getattr(motion, f.name), np.ndarray)
    }
    return dataclasses.replace(motion, **arrays)
