"""The demonstrator's side of the pipeline: a capture read and fitted, synthetic captures, its recording.

``load`` turns a capture file into a :class:`Demonstration` (gaps filled, smoothed, arm angles
fitted); ``synthetic`` writes captures with known joint angles; ``recording`` draws one in Rerun.
"""

from lerobot_xekbc.demonstration.load import (
    AUTO_SMOOTHING,
    DEFAULT_MAX_GAP_FRAMES,
    DEFAULT_SMOOTHING,
    Demonstration,
    DemonstrationOptions,
    arm_demonstrations,
    load_arms,
    load_demonstration,
    prepare,
    prepare_arms,
    summarize,
    world_arm_points,
)

__all__ = [
    "DEFAULT_MAX_GAP_FRAMES",
    "AUTO_SMOOTHING",
    "DEFAULT_SMOOTHING",
    "Demonstration",
    "DemonstrationOptions",
    "arm_demonstrations",
    "load_arms",
    "load_demonstration",
    "prepare",
    "prepare_arms",
    "summarize",
    "world_arm_points",
]
