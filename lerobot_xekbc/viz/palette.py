"""The project's colours: one per method and one per embodiment, the same in every Rerun recording
(0-255 RGB) and every matplotlib figure (0-1 RGB, through :func:`mpl`).

Methods: the human's motion (and the target it becomes for each robot), IK, JAM and IMK, the IMK
reference a simulated rollout is measured against, and the rollout. Embodiments: the paper's colours
(red human, purple NAO, green AMIR, blue MH5, orange LBR); any other robot gets one of the remaining
colours chosen by its name, so it keeps it from one recording or figure to the next.
"""

from __future__ import annotations

import zlib

Rgb = tuple[int, int, int]

HUMAN = "human"

METHOD_COLORS: dict[str, Rgb] = {
    HUMAN: (214, 39, 40),
    "target": (214, 39, 40),  # the human's motion scaled to a robot: the human's colour
    "placed": (227, 119, 194),  # the target path where IMK placed it into reach
    "ik": (31, 119, 180),
    "jam": (255, 127, 14),
    "imk": (44, 160, 44),
    "reference": (64, 64, 64),
    "rollout": (23, 190, 207),
}

EMBODIMENT_COLORS: dict[str, Rgb] = {
    HUMAN: (214, 39, 40),
    "nao": (148, 103, 189),
    "amir": (44, 160, 44),
    "mh5": (31, 119, 180),
    "lbr": (255, 127, 14),
}
OTHER_ROBOT_COLORS: tuple[Rgb, ...] = (
    (140, 86, 75),
    (188, 189, 34),
    (127, 127, 127),
    (23, 190, 207),
    (227, 119, 194),
    (0, 0, 128),
)

# How far each method's series is lightened towards white in plots of every embodiment's motions.
METHOD_LIGHTNESS = {"imk": 0.0, "jam": 0.35, "ik": 0.6}

SKELETON_COLOR: Rgb = (170, 170, 180)
ROBOT_BODY_COLOR: Rgb = (180, 180, 190)
ROBOT_CHAIN_COLOR: Rgb = (40, 40, 40)
ARM_MODEL_COLOR: Rgb = (0, 128, 128)  # the human arm model fitted to the keypoints


def method_color(method: str) -> Rgb:
    """The colour of ``method`` ('human', 'target', 'placed', 'ik', 'jam', 'imk', 'reference', 'rollout')."""
    try:
        return METHOD_COLORS[method.lower()]
    except KeyError:
        raise KeyError(f"no colour for method {method!r}; known: {', '.join(METHOD_COLORS)}") from None


def embodiment_color(name: str) -> Rgb:
    """The colour of the human or a robot card name; an unknown robot's is fixed by its name."""
    key = name.lower()
    if key in EMBODIMENT_COLORS:
        return EMBODIMENT_COLORS[key]
    return OTHER_ROBOT_COLORS[zlib.crc32(key.encode("utf-8")) % len(OTHER_ROBOT_COLORS)]


def series_color(embodiment: str, method: str) -> Rgb:
    """The colour of one embodiment's ``method`` motion where all of them share a plot: the
    embodiment's hue, full for IMK (and the human), lighter for JAM, lightest for IK."""
    color = embodiment_color(embodiment)
    lightness = METHOD_LIGHTNESS.get(method.lower(), 0.0) if embodiment.lower() != HUMAN else 0.0
    return tuple(int(round(c + (255 - c) * lightness)) for c in color)  # type: ignore[return-value]


def mpl(color: Rgb) -> tuple[float, float, float]:
    """``color`` as matplotlib's 0-1 RGB."""
    return tuple(channel / 255.0 for channel in color)  # type: ignore[return-value]
