"""Blueprint pieces: 3D views whose eye is framed on what they show.

A recording sends one blueprint; its 3D views open looking at the content's bounding sphere from a
distance at which it fills a 50-degree vertical field of view (the viewer's own is somewhat wider,
about 55 degrees, so the content keeps a margin), from in front of the drawn path: along its plane's
normal, on the side away from the arm's base, tilted up and to the side so the arm's depth shows.
"""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

UP = np.array([0.0, 0.0, 1.0])
FIELD_OF_VIEW_DEG = 50.0
DEFAULT_FACING = np.array([1.0, -1.0, 0.6]) / np.linalg.norm([1.0, -1.0, 0.6])
TILT_UP = 0.45
TILT_SIDE = 0.55
MIN_RADIUS_M = 0.05


def _finite(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    return points[np.isfinite(points).all(axis=1)]


def facing(path: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Unit direction from the content towards the eye: the normal of ``path``'s best-fit plane, on the
    side away from ``base`` (where the arm starts), tilted up and sideways; a default oblique view
    when the path is too short, nearly straight or horizontal."""
    path = _finite(path)
    if len(path) < 3:
        return DEFAULT_FACING.copy()
    centre = path.mean(axis=0)
    _, spread, axes = np.linalg.svd(path - centre, full_matrices=False)
    normal = axes[-1]
    if spread[1] < 1e-6 or abs(normal @ UP) > 0.9:
        return DEFAULT_FACING.copy()
    normal = normal - (normal @ UP) * UP
    normal /= np.linalg.norm(normal)
    if base is not None and normal @ (centre - np.asarray(base, dtype=float)) < 0:
        normal = -normal
    side = np.cross(UP, normal)
    direction = normal + TILT_SIDE * side + TILT_UP * UP
    return direction / np.linalg.norm(direction)


def eye_controls(points: np.ndarray, direction: np.ndarray | None = None) -> rrb.EyeControls3D:
    """An orbital Z-up eye looking at the centre of ``points``' bounding box from ``direction`` (unit,
    from the content towards the eye), far enough for the bounding sphere to fit the view."""
    points = _finite(points)
    if len(points) == 0:
        raise ValueError("a framed view needs at least one finite point")
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    radius = max(float(np.linalg.norm(high - low)) / 2, MIN_RADIUS_M)
    distance = radius / np.sin(np.radians(FIELD_OF_VIEW_DEG) / 2)
    direction = DEFAULT_FACING if direction is None else np.asarray(direction, dtype=float)
    direction = direction / np.linalg.norm(direction)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital, position=centre + distance * direction, look_target=centre, eye_up=UP
    )


def framed_view(
    name: str, origin: str, points: np.ndarray, direction: np.ndarray | None = None
) -> rrb.Spatial3DView:
    """A 3D view of the entities under ``origin``, its eye framed on ``points`` (in ``origin``'s frame)."""
    return rrb.Spatial3DView(name=name, origin=origin, eye_controls=eye_controls(points, direction))
