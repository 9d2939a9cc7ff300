"""Points from several calibrated views: undistortion, confidence-weighted DLT, outlier views dropped.

Everything is vectorised over points: a capture's frames x keypoints are solved together. Image
points are first undistorted to normalised camera coordinates (``cv2.undistortPoints``, or
``cv2.fisheye.undistortPoints``), where each camera's projection is its [R | t]. Reprojection errors
are measured there and multiplied by the camera's focal length: undistorted pixels.

Outlier views are dropped RANSAC-style, exhaustively: every pair of observing views, and (up to
:data:`MAX_SUBSET_CAMERAS` cameras) every larger set of them, gives a hypothesis point; the one that
most views reproject within ``max_error_px`` of (ties: the smallest summed error over every observing
view, each capped at :data:`OUTLIER_COST_FACTOR` times the limit, so that of two pairs the one the
other views nearly agree with wins) picks the inlier views, and the point is solved again from them
alone. The larger sets matter on real detections: two views' point fits those two exactly and may
leave a third view, which agrees with both within the detector's noise, just beyond the limit;
solved from all three, each is within it.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.skeleton.calibration import Camera

MAX_SUBSET_CAMERAS = 6
"""Up to this many cameras every set of two or more views is a hypothesis; above, the pairs and all views."""

OUTLIER_COST_FACTOR = 3.0
"""A view's error counts in the tie-break up to this many times ``max_error_px``."""


def hypothesis_views(cameras: int) -> list[tuple[int, ...]]:
    """The sets of views whose points are tried: pairs first, then larger sets (see the module docstring)."""
    views = range(cameras)
    if cameras <= MAX_SUBSET_CAMERAS:
        return [s for size in range(2, cameras + 1) for s in itertools.combinations(views, size)]
    return [*itertools.combinations(views, 2), tuple(views)]


def undistort(camera: Camera, pixels: np.ndarray) -> np.ndarray:
    """Normalised, undistorted image coordinates (..., 2) of pixel points (..., 2) seen by ``camera``."""
    import cv2

    shape = pixels.shape
    pts = np.ascontiguousarray(np.nan_to_num(pixels, nan=0.0).reshape(-1, 1, 2), dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(shape)
    if camera.fisheye:
        out = cv2.fisheye.undistortPoints(pts, camera.K, camera.dist)
    else:
        out = cv2.undistortPoints(pts, camera.K, camera.dist)
    return out.reshape(shape)


def project(camera: Camera, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of world points (N, 3) through ``camera``'s lens model."""
    import cv2
    from scipy.spatial.transform import Rotation

    # SciPy's rotation vector, not cv2.Rodrigues(R): OpenCV reads a rotation under 1e-5 rad as none
    rvec = Rotation.from_matrix(camera.R).as_rotvec()
    pts = np.ascontiguousarray(points.reshape(-1, 1, 3), dtype=np.float64)
    if camera.fisheye:
        out = cv2.fisheye.projectPoints(pts, rvec, camera.t, camera.K, camera.dist)[0]
    else:
        out = cv2.projectPoints(pts, rvec, camera.t, camera.K, camera.dist)[0]
    return out.reshape(-1, 2)


def dlt(extrinsics: np.ndarray, uv: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted DLT: (N, 3) points from (C, 3, 4) projections, (N, C, 2) normalised points and
    (N, C) weights (0 = view not used). Points with fewer than two weighted views are NaN.

    Each view gives the rows w (x P3 - P1), w (y P3 - P2); the point minimises their squared sum
    with its homogeneous coordinate fixed to 1 (3x3 normal equations; the points lie near the
    origin of the solving frame, never at infinity), and falls back to the smallest eigenvector
    of the 4x4 system where those are singular.
    """
    p1, p2, p3 = extrinsics[:, 0], extrinsics[:, 1], extrinsics[:, 2]  # (C, 4)
    a1 = uv[..., 0:1] * p3 - p1  # (N, C, 4)
    a2 = uv[..., 1:2] * p3 - p2
    w2 = (weights**2)[..., None]
    m = np.einsum("nci,ncj->nij", w2 * a1, a1) + np.einsum("nci,ncj->nij", w2 * a2, a2)
    few = (weights > 0).sum(axis=1) < 2
    lhs = m[:, :3, :3].copy()
    lhs[few] = np.eye(3)
    try:
        x = np.linalg.solve(lhs, -m[:, :3, 3:4])[..., 0]
    except np.linalg.LinAlgError:
        _, vecs = np.linalg.eigh(m)
        v = vecs[..., :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = v[:, :3] / v[:, 3:4]
    x[few] = np.nan
    return x


def reprojection_errors(
    extrinsics: np.ndarray, focal: np.ndarray, uv: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(N, C) errors in undistorted pixels of points (N, 3) against observations (N, C, 2), and
    (N, C) depths (a point behind a camera has depth <= 0)."""
    proj, depth = _projected(extrinsics, points)
    with np.errstate(invalid="ignore"):
        err = np.linalg.norm(proj - uv, axis=-1) * focal[None, :]
    return err, depth


def _projected(extrinsics: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, C, 2) normalised image coordinates of points (N, 3) in every camera, and (N, C) depths."""
    homog = np.concatenate([points, np.ones((len(points), 1))], axis=1)
    cam = np.einsum("cij,nj->nci", extrinsics, homog)  # (N, C, 3)
    depth = cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return cam[..., :2] / depth[..., None], depth


@dataclass(frozen=True, eq=False)
class Triangulated:
    """Per point: position (NaN when not solved), views used, per-view errors and the mean error."""

    points: np.ndarray  # (N, 3)
    used: np.ndarray  # (N, C) bool
    view_error_px: np.ndarray  # (N, C) reprojection error of every observing view (NaN: not observing)
    error_px: np.ndarray  # (N,) mean error over the views used (NaN when not solved)
    confidence: np.ndarray  # (N,) mean confidence of the views used (0 when not solved)
    dropped: np.ndarray  # (N, C) bool: observing views rejected as outliers


def triangulate(
    cameras: Sequence[Camera],
    uv: np.ndarray,
    confidence: np.ndarray,
    *,
    min_views: int = 2,
    min_confidence: float = 0.1,
    max_error_px: float = 15.0,
    prior: np.ndarray | None = None,
) -> Triangulated:
    """Solve (N, C, 2) normalised observations with (N, C) confidences; see the module docstring.

    A view observes a point when its confidence is at least ``min_confidence``; a point needs
    ``min_views`` inlier views (reprojection error at most ``max_error_px``, in front of the camera).
    ``prior`` (N, 3, world; NaN rows: none) is where each point is expected (its neighbours in time):
    between hypotheses with as many inlier views, each observing view's distance between the
    hypothesis and the prior counts in the tie-break like an error (capped the same way).
    """
    # Solve in coordinates centred on the cameras and scaled by their spread: better conditioned,
    # and the same solution whatever world frame and unit the calibration uses.
    centres = np.stack([cam.centre for cam in cameras])
    origin = centres.mean(axis=0)
    spread = float(np.linalg.norm(centres - origin, axis=1).mean()) or 1.0
    world_from_solve = np.eye(4)
    world_from_solve[:3, :3] *= spread
    world_from_solve[:3, 3] = origin
    extr = np.stack([cam.extrinsics for cam in cameras]) @ world_from_solve
    focal = np.array([cam.focal for cam in cameras])
    n, c = confidence.shape
    observed = (confidence >= min_confidence) & (confidence > 0) & np.isfinite(uv).all(axis=-1)
    uv = np.where(observed[..., None], uv, 0.0)
    weights = np.where(observed, confidence, 0.0)
    prior_uv = None
    if prior is not None:
        expected = (np.asarray(prior, float) - origin) / spread
        has_prior = np.isfinite(expected).all(axis=1)
        prior_uv, prior_depth = _projected(extr, np.nan_to_num(expected))
        prior_seen = observed & has_prior[:, None] & (prior_depth > 0)
    best_count = np.zeros(n, dtype=np.int64)
    best_cost = np.full(n, np.inf)
    best_inliers = np.zeros((n, c), dtype=bool)
    for views in hypothesis_views(c):
        seen = observed[:, views].all(axis=1)
        if not seen.any():
            continue
        idx = np.flatnonzero(seen)
        w = np.zeros((len(idx), c))
        w[:, views] = weights[idx][:, views]
        x = dlt(extr, uv[idx], w)
        err, depth = reprojection_errors(extr, focal, uv[idx], x)
        inl = observed[idx] & (err <= max_error_px) & (depth > 0)
        count = inl.sum(axis=1)
        cap = OUTLIER_COST_FACTOR * max_error_px
        capped = np.where(depth > 0, np.minimum(np.nan_to_num(err, nan=cap), cap), cap)
        cost = np.where(observed[idx], capped, 0.0).sum(axis=1)
        if prior_uv is not None:
            apart, _ = reprojection_errors(extr, focal, np.nan_to_num(prior_uv[idx]), x)
            cost += np.where(prior_seen[idx], np.minimum(np.nan_to_num(apart, nan=cap), cap), 0.0).sum(axis=1)
        better = (count > best_count[idx]) | ((count == best_count[idx]) & (cost < best_cost[idx]))
        sel = idx[better]
        best_count[sel], best_cost[sel], best_inliers[sel] = count[better], cost[better], inl[better]
    solved = best_count >= max(min_views, 2)
    points = np.full((n, 3), np.nan)
    used = np.zeros((n, c), dtype=bool)
    if solved.any():
        idx = np.flatnonzero(solved)
        x = dlt(extr, uv[idx], np.where(best_inliers[idx], weights[idx], 0.0))
        err, depth = reprojection_errors(extr, focal, uv[idx], x)
        inl = observed[idx] & (err <= max_error_px) & (depth > 0)
        changed = (inl != best_inliers[idx]).any(axis=1) & (inl.sum(axis=1) >= max(min_views, 2))
        if changed.any():  # the refined point may admit (or lose) a view: solve once more from those
            sub = idx[changed]
            x[changed] = dlt(extr, uv[sub], np.where(inl[changed], weights[sub], 0.0))
            best_inliers[sub] = inl[changed]
        points[idx] = x
        used[idx] = best_inliers[idx]
    err, _ = reprojection_errors(extr, focal, uv, np.nan_to_num(points))
    points = origin + spread * points
    view_error = np.where(observed & np.isfinite(points).all(axis=1)[:, None], err, np.nan)
    with np.errstate(invalid="ignore"):
        mean_err = np.where(used, view_error, 0.0).sum(axis=1) / used.sum(axis=1)
        conf = np.where(used, confidence, 0.0).sum(axis=1) / np.maximum(used.sum(axis=1), 1)
    mean_err[~solved] = np.nan
    return Triangulated(points, used, view_error, mean_err, conf, observed & ~used & solved[:, None])
