"""Several OpenPose 2D camera folders and a calibration -> the demonstrator as a :class:`Body25Sequence`.

Steps: the files are synchronised by frame number (:mod:`openpose2d`), the points undistorted,
the people of each frame associated across views, tracked over time, the demonstrator chosen, and
their keypoints (and right hand) triangulated with outlier views dropped (:mod:`triangulation`).

Association: two detections in two cameras are the same person when the median symmetric epipolar
distance of their common keypoints is at most ``association_px``; detections are merged greedily
(lowest distance first) into groups of at most one detection per camera, every pair in a group
within the limit. A group seen by two or more cameras is a person in 3D; its centre is the mean of
its triangulated keypoints.

Tracking: each frame's people are linked to the tracks of earlier frames, nearest first, when the
centre moved at most ``track_gate_m`` plus ``max_speed_m_s`` times the time since the track was last
seen; a track unseen for ``max_lost_s`` ends. The demonstrator (``person``): ``most-views``, the
track with the most camera detections over the capture (ties: nearest the rig centre); or, among
the tracks present at least half as long as the longest, ``largest``, the one who looks largest to
the cameras (the median over its frames of its apparent size: the diagonal of its keypoints'
bounding box in undistorted image coordinates, in focal lengths, averaged over the views that see
it; the 3D size over the distance, so a smaller or farther person looks smaller), or ``centre``, the
one whose median distance to the rig centre (the point nearest every camera's optical axis) is
smallest.

Triangulation runs twice over the demonstrator's frames: the second time, where a keypoint's views
disagree (hypotheses with as many inlier views), the answer nearest the median of its points over
``temporal_window`` frames either side wins, so that a keypoint does not jump between two views'
answers from one frame to the next.
"""

from __future__ import annotations

import dataclasses
import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import (
    NUM_HAND_KEYPOINTS,
    UNIT_SCALES,
    Body25Sequence,
    build_sequence,
    detect_up_axis,
    up_rotation,
)
from lerobot_xekbc.skeleton.calibration import (
    Camera,
    Rig,
    check_image_size,
    describe_rig,
    match_cameras,
    read_calibration,
)
from lerobot_xekbc.skeleton.openpose import OPENPOSE_MODELS, model_keypoint_names, to_body25
from lerobot_xekbc.skeleton.openpose2d import SyncedViews, read_camera_folder, synchronise
from lerobot_xekbc.skeleton.triangulation import Triangulated, triangulate, undistort

PERSON_RULES = ("most-views", "largest", "centre")


@dataclass(frozen=True)
class TriangulationOptions:
    """How views are combined (see the module docstring for the association and person rules)."""

    min_views: int = 2
    min_confidence: float = 0.1
    max_error_px: float = 15.0
    association_px: float = 25.0
    person: str = "most-views"
    model: str = "auto"
    fps: float = 30.0
    up: str = "auto"
    offsets: tuple[int, ...] | None = None
    calibration_units: str | None = None
    track_gate_m: float = 0.4
    max_speed_m_s: float = 2.5
    max_lost_s: float = 1.0
    temporal_window: int = 2

    def check(self) -> None:
        """Refuse values outside their ranges, naming the option."""
        if not isinstance(self.min_views, int) or self.min_views < 2:
            raise DemoFormatError(
                f"min_views must be an integer >= 2 (a point needs two views), got {self.min_views!r}"
            )
        for name in ("max_error_px", "association_px", "fps", "track_gate_m", "max_speed_m_s", "max_lost_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise DemoFormatError(f"{name} must be a positive number, got {value!r}")
        if not isinstance(self.temporal_window, int) or self.temporal_window < 0:
            raise DemoFormatError(
                f"temporal_window must be an integer >= 0 (frames either side; 0: none), got {self.temporal_window!r}"
            )
        if not (0 <= self.min_confidence <= 1):
            raise DemoFormatError(f"min_confidence must be within 0..1, got {self.min_confidence!r}")
        if self.person not in PERSON_RULES and not str(self.person).isdigit():
            raise DemoFormatError(
                f"person must be one of {', '.join(PERSON_RULES)} or a track id from the report, got {self.person!r}"
            )
        if self.model != "auto" and self.model not in OPENPOSE_MODELS:
            raise DemoFormatError(
                f"model must be 'auto' or one of {', '.join(OPENPOSE_MODELS)}, got {self.model!r}"
            )


@dataclass(frozen=True, eq=False)
class MultiviewCapture:
    """The demonstrator triangulated, with per frame and keypoint the views used and the error."""

    sequence: Body25Sequence
    cameras: tuple[Camera, ...]
    first_frame: int
    error_px: np.ndarray  # (T, K) mean reprojection error (undistorted px) in the files' keypoint order
    used: np.ndarray  # (T, K, C) views used
    view_error_px: np.ndarray  # (T, K, C)
    dropped: np.ndarray  # (T, K, C) views rejected as outliers
    pixels: (
        np.ndarray
    )  # (T, C, K, 3) the demonstrator's 2D keypoints (x, y px, score) as each camera saw them
    world_from_calibration: (
        np.ndarray
    )  # 3x3 rotation from the calibration's world to the sequence's Z-up world
    report: dict[str, Any] = field(default_factory=dict)


SINGLE_VIEW_MESSAGE = (
    "one camera folder gives no depth; add a second calibrated camera's folder (xekbc triangulate CAM1 CAM2 "
    "--calibration FILE --out DIR), or use a 3D source (OpenPose --3d, TRC, BVH, Azure Kinect)"
)


def _normalised(cameras: Sequence[Camera], synced: SyncedViews, hand: bool) -> tuple[np.ndarray, np.ndarray]:
    """(C, T, P, K, 2) undistorted points and (C, T, P, K) confidences on the common clock."""
    arrays = [v.hand if hand else v.body for v in synced.views]
    k = NUM_HAND_KEYPOINTS if hand else synced.views[0].keypoint_count
    most = max(v.body.shape[1] for v in synced.views)
    c, t = len(cameras), synced.num_frames
    uv = np.zeros((c, t, most, k, 2))
    conf = np.zeros((c, t, most, k))
    for i, (cam, arr, slot) in enumerate(zip(cameras, arrays, synced.slots, strict=True)):
        if arr is None:
            continue
        p = arr.shape[1]
        uv[i, slot, :p] = undistort(cam, arr[..., :2])
        conf[i, slot, :p] = arr[..., 2]
    return uv, conf


def _essential(a: Camera, b: Camera) -> np.ndarray:
    """E with x_b^T E x_a = 0 for normalised homogeneous points of one world point."""
    rot = b.R @ a.R.T
    t = b.t - rot @ a.t
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return tx @ rot


def _pair_costs(
    cameras: Sequence[Camera], uv: np.ndarray, seen: np.ndarray
) -> dict[tuple[int, int], np.ndarray]:
    """Per camera pair (a, b): (T, Pa, Pb) median symmetric epipolar distance (px), inf where under 3 common keypoints."""
    costs = {}
    for a, b in itertools.combinations(range(len(cameras)), 2):
        e = _essential(cameras[a], cameras[b])
        xa = np.concatenate([uv[a], np.ones(uv[a].shape[:-1] + (1,))], axis=-1)[:, :, None]  # (T, P, 1, K, 3)
        xb = np.concatenate([uv[b], np.ones(uv[b].shape[:-1] + (1,))], axis=-1)[:, None]  # (T, 1, P, K, 3)
        line_b = xa @ e.T  # epipolar lines in b
        line_a = xb @ e  # in a
        num = np.abs((xb * line_b).sum(-1))
        with np.errstate(divide="ignore", invalid="ignore"):
            d = 0.5 * (
                num / np.linalg.norm(line_b[..., :2], axis=-1) * cameras[b].focal
                + num / np.linalg.norm(line_a[..., :2], axis=-1) * cameras[a].focal
            )
        common = seen[a][:, :, None] & seen[b][:, None]
        d = np.where(common, d, np.nan)
        enough = common.sum(-1) >= 3
        with np.errstate(all="ignore"):
            med = np.sort(d, axis=-1)  # NaN last
            count = common.sum(-1)
            pick = np.clip((count - 1) // 2, 0, None)
            cost = np.take_along_axis(med, pick[..., None], axis=-1)[..., 0]
        costs[(a, b)] = np.where(enough, cost, np.inf)
    return costs


def _groups_of_frame(t: int, costs: dict, limit: float, detections: list[list[int]]) -> list[dict[int, int]]:
    """Greedy complete-linkage grouping of one frame's detections (camera -> person index)."""
    edges = []
    for (a, b), cost in costs.items():
        for pa in detections[a]:
            for pb in detections[b]:
                value = cost[t, pa, pb]
                if value <= limit:
                    edges.append((float(value), a, pa, b, pb))
    edges.sort()
    group_of: dict[tuple[int, int], int] = {}
    groups: dict[int, dict[int, int]] = {}
    new_ids = itertools.count()

    def cost_of(c1: int, p1: int, c2: int, p2: int) -> float:
        return float(costs[(c1, c2)][t, p1, p2] if c1 < c2 else costs[(c2, c1)][t, p2, p1])

    for _, a, pa, b, pb in edges:
        ga, gb = group_of.get((a, pa)), group_of.get((b, pb))
        if ga is not None and ga == gb:
            continue
        members_a = groups[ga] if ga is not None else {a: pa}
        members_b = groups[gb] if gb is not None else {b: pb}
        if set(members_a) & set(members_b):
            continue
        if any(
            cost_of(c1, p1, c2, p2) > limit for c1, p1 in members_a.items() for c2, p2 in members_b.items()
        ):
            continue
        merged = {**members_a, **members_b}
        gid = ga if ga is not None else gb if gb is not None else next(new_ids)
        for old in (ga, gb):
            if old is not None and old != gid:
                del groups[old]
        groups[gid] = merged
        for cam, person in merged.items():
            group_of[(cam, person)] = gid
    return list(groups.values())


@dataclass
class _Track:
    ident: int
    frames: list[int] = field(default_factory=list)
    groups: list[int] = field(default_factory=list)
    centres: list[np.ndarray] = field(default_factory=list)
    views: int = 0


def _track(
    frames: np.ndarray, centres: np.ndarray, views: np.ndarray, fps: float, options: TriangulationOptions
) -> list[_Track]:
    """Link the groups (frame, centre, view count) over time, nearest first, within the moving gate."""
    tracks: list[_Track] = []
    active: list[_Track] = []
    max_lost = options.max_lost_s * fps
    by_frame: dict[int, list[int]] = {}
    for i, t in enumerate(frames.tolist()):
        if np.isfinite(centres[i]).all():
            by_frame.setdefault(t, []).append(i)
    for t in sorted(by_frame):
        idx = by_frame[t]
        active = [tr for tr in active if t - tr.frames[-1] <= max_lost]
        pairs = []
        for tr in active:
            gate = options.track_gate_m + options.max_speed_m_s * (t - tr.frames[-1]) / fps
            for i in idx:
                d = float(np.linalg.norm(centres[i] - tr.centres[-1]))
                if d <= gate:
                    pairs.append((d, tr.ident, i))
        pairs.sort()
        taken_tracks, taken_groups = set(), set()
        by_id = {tr.ident: tr for tr in active}
        for _, ident, i in pairs:
            if ident in taken_tracks or i in taken_groups:
                continue
            taken_tracks.add(ident)
            taken_groups.add(i)
            tr = by_id[ident]
            tr.frames.append(int(t))
            tr.groups.append(int(i))
            tr.centres.append(centres[i])
            tr.views += int(views[i])
        for i in idx:
            if i not in taken_groups:
                tr = _Track(len(tracks), [int(t)], [int(i)], [centres[i]], int(views[i]))
                tracks.append(tr)
                active.append(tr)
    return tracks


def _apparent_sizes(
    uv: np.ndarray, seen: np.ndarray, group_frames: np.ndarray, members: list[dict[int, int]]
) -> np.ndarray:
    """(G,) per group the mean over its views of the diagonal of its seen keypoints' bounding box in
    undistorted image coordinates (focal lengths): the person's size over their distance (NaN: no
    view with two keypoints)."""
    rows = [
        (g, cam, int(t), person)
        for g, (t, group) in enumerate(zip(group_frames, members, strict=True))
        for cam, person in group.items()
    ]
    g_idx, cams, frames, people = (np.array(column) for column in zip(*rows, strict=True))
    pts, ok = uv[cams, frames, people], seen[cams, frames, people]  # (M, K, 2), (M, K)
    low = np.where(ok[..., None], pts, np.inf).min(axis=1)
    high = np.where(ok[..., None], pts, -np.inf).max(axis=1)
    enough = ok.sum(axis=1) >= 2
    diagonal = np.linalg.norm(np.where(enough[:, None], high - low, 0.0), axis=1)
    total = np.bincount(g_idx, weights=np.where(enough, diagonal, 0.0), minlength=len(members))
    views = np.bincount(g_idx, weights=enough.astype(float), minlength=len(members))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(views > 0, total / views, np.nan)


def _extents(points: np.ndarray) -> np.ndarray:
    """(G,) the 3D bounding-box diagonal (m) of each group's triangulated keypoints (NaN: fewer than two)."""
    ok = np.isfinite(points).all(axis=-1)
    low = np.where(ok[..., None], points, np.inf).min(axis=1)
    high = np.where(ok[..., None], points, -np.inf).max(axis=1)
    enough = ok.sum(axis=1) >= 2
    return np.where(enough, np.linalg.norm(np.where(enough[:, None], high - low, 0.0), axis=1), np.nan)


def _track_median(values: np.ndarray, tr: _Track) -> float:
    """The median of a per-group value over a track's groups (NaN when it has none)."""
    picked = values[np.asarray(tr.groups)]
    picked = picked[np.isfinite(picked)]
    return float(np.median(picked)) if len(picked) else float("nan")


def _choose(tracks: list[_Track], centre: np.ndarray, rule: str, sizes: np.ndarray) -> tuple[_Track, str]:
    def distance(tr: _Track) -> float:
        return float(np.median(np.linalg.norm(np.array(tr.centres) - centre, axis=1)))

    if rule not in PERSON_RULES:
        match = [tr for tr in tracks if str(tr.ident) == str(rule)]
        if not match:
            listed = ", ".join(
                f"{tr.ident} ({len(tr.frames)} frames, {tr.views} detections)" for tr in tracks
            )
            raise DemoFormatError(f"person {rule!r}: no such tracked person; the tracks are {listed}")
        best = match[0]
        return (
            best,
            f"track {best.ident} (given), {best.views} camera detections over {len(best.frames)} frames",
        )
    if rule == "most-views":
        best = max(tracks, key=lambda tr: (tr.views, -distance(tr)))
        why = f"the person with the most camera detections ({best.views} over {len(best.frames)} frames)"
        return best, why
    longest = max(len(tr.frames) for tr in tracks)
    candidates = [tr for tr in tracks if len(tr.frames) >= longest / 2]
    among = "among those present at least half as long as the longest"
    if rule == "largest":

        def size(tr: _Track) -> float:
            value = _track_median(sizes, tr)
            return value if np.isfinite(value) else -np.inf

        best = max(candidates, key=lambda tr: (size(tr), -distance(tr)))
        others = [size(tr) for tr in candidates if tr is not best]
        than = f", {size(best) / max(others):.2f} times the next" if others and max(others) > 0 else ""
        why = (
            f"the person who looks largest to the cameras (median apparent size {size(best):.3f} focal "
            f"lengths{than}) {among}"
        )
    else:
        best = min(candidates, key=distance)
        why = f"the person nearest the rig centre (median {distance(best):.2f} m) {among}"
    return best, why


def _close_frames(
    chosen: _Track, frames: np.ndarray, centres: np.ndarray, gate: float, count: int
) -> np.ndarray:
    """(T,) True where another person's centre is within ``gate`` of the demonstrator's: the frames
    where the two could have been swapped."""
    close = np.zeros(count, dtype=bool)
    mine = dict(zip(chosen.frames, chosen.groups, strict=True))
    for i, (t, centre) in enumerate(zip(frames, centres, strict=True)):
        g = mine.get(int(t))
        if g is not None and g != i and np.linalg.norm(centre - centres[g]) <= gate:
            close[t] = True
    return close


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _solve_groups(
    cameras: Sequence[Camera],
    uv: np.ndarray,
    conf: np.ndarray,
    frames: np.ndarray,
    members: list[dict[int, int]],
    options: TriangulationOptions,
    prior: np.ndarray | None = None,
) -> Triangulated:
    """Triangulate every group's keypoints at once: result points are (G * K); ``prior`` (G * K, 3)
    is where each is expected (see :func:`triangulate`)."""
    c, k = len(cameras), uv.shape[3]
    g = len(members)
    guv = np.zeros((g, k, c, 2))
    gconf = np.zeros((g, k, c))
    for i, (t, group) in enumerate(zip(frames, members, strict=True)):
        for cam, person in group.items():
            guv[i, :, cam] = uv[cam, t, person]
            gconf[i, :, cam] = conf[cam, t, person]
    return triangulate(
        cameras,
        guv.reshape(g * k, c, 2),
        gconf.reshape(g * k, c),
        min_views=options.min_views,
        min_confidence=options.min_confidence,
        max_error_px=options.max_error_px,
        prior=prior,
    )


def neighbour_median(frames: np.ndarray, points: np.ndarray, window: int) -> np.ndarray:
    """(F, K, 3) per frame of ``frames`` (sorted, F) the median of ``points`` (F, K, 3) over the
    ``window`` frames either side, the frame itself left out; NaN where fewer than two were solved.
    Where a keypoint's views disagree, it says which answer its neighbours in time support."""
    t0, length = int(frames.min()), int(frames.max() - frames.min()) + 1
    timeline = np.full((length + 2 * window, *points.shape[1:]), np.nan)
    timeline[frames - t0 + window] = points
    shifts = [s for s in range(-window, window + 1) if s != 0]
    around = np.stack([timeline[frames - t0 + window + s] for s in shifts])  # (S, F, K, 3)
    enough = np.isfinite(around[..., 0]).sum(axis=0) >= 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods
        median = np.nanmedian(around, axis=0)
    median[~enough] = np.nan
    return median


PERSON_SIZE_M = (0.3, 4.0)
"""Accepted median extent (bounding-box diagonal, m) of the triangulated people: a body is 0.5-2 m."""


def _check_scale(points: np.ndarray, rig: Rig, source: str) -> None:
    """Refuse people whose size shows the calibration's translations in another unit (the tracking
    gates and the skeleton checks are in metres)."""
    with np.errstate(all="ignore"):
        extent = np.linalg.norm(np.nanmax(points, axis=1) - np.nanmin(points, axis=1), axis=1)
    extent = extent[np.isfinite(extent) & (extent > 0)]
    if not len(extent):
        return
    size = float(np.median(extent))
    low, high = PERSON_SIZE_M
    if low <= size <= high:
        return
    current = UNIT_SCALES[rig.units]
    fits = [u for u, scale in UNIT_SCALES.items() if u != rig.units and low <= size * scale / current <= high]
    hint = (
        f"; in {fits[0]} they would measure {size * UNIT_SCALES[fits[0]] / current:.2f} m: pass --calibration-units {fits[0]}"
        if fits
        else ""
    )
    raise DemoFormatError(
        f"{source}: the triangulated people measure {size:.3g} m across (median bounding-box diagonal; a body is "
        f"0.5-2 m) with the calibration's translations in {rig.units} ({rig.source}){hint}"
    )


def _stats(values: np.ndarray) -> dict[str, float | None]:
    values = values[np.isfinite(values)]
    if not len(values):
        return {"mean": None, "median": None, "p95": None}
    return {
        "mean": round(float(values.mean()), 3),
        "median": round(float(np.median(values)), 3),
        "p95": round(float(np.percentile(values, 95)), 3),
    }


def triangulate_views(
    folders: Sequence[str | Path],
    calibration: str | Path | Rig,
    options: TriangulationOptions = TriangulationOptions(),
) -> MultiviewCapture:
    """Read the camera folders, match them to the calibration's cameras and triangulate the demonstrator."""
    options.check()
    folders = [Path(f) for f in folders]
    if len(folders) < 2:
        raise DemoFormatError(f"{folders[0] if folders else 'no folder'}: {SINGLE_VIEW_MESSAGE}")
    rig = (
        calibration
        if isinstance(calibration, Rig)
        else read_calibration(calibration, units=options.calibration_units)
    )
    cameras, match_note = match_cameras(rig, [f.name for f in folders])
    views = [read_camera_folder(f) for f in folders]
    counts = {v.keypoint_count for v in views}
    if len(counts) > 1:
        detail = ", ".join(f"{v.name} {v.keypoint_count}" for v in views)
        raise DemoFormatError(
            f"the camera folders hold different keypoint models ({detail} keypoints per person)"
        )
    notes = list(rig.notes) + [match_note]
    for cam, view in zip(cameras, views, strict=True):
        note = check_image_size(
            cam, view.body, f"{view.folder} (calibration {rig.source}, camera {cam.name!r})"
        )
        if note:
            notes.append(note)
    synced = synchronise(views, options.offsets)
    notes += synced.notes
    uv, conf = _normalised(cameras, synced, hand=False)
    seen = conf >= max(options.min_confidence, 1e-12)
    costs = _pair_costs(cameras, uv, seen)
    present = seen.any(-1)  # (C, T, P)
    group_frames, members = [], []
    for t in range(synced.num_frames):
        detections = [list(np.flatnonzero(present[c, t])) for c in range(len(cameras))]
        for group in _groups_of_frame(t, costs, options.association_px, detections):
            group_frames.append(t)
            members.append(group)
    if not members:
        raise DemoFormatError(
            f"{', '.join(map(str, folders))}: no person is seen consistently by two cameras in any frame "
            f"(epipolar distance within {options.association_px:g} px); is the calibration for these cameras, "
            "matched in the right order, and in the right units?"
        )
    group_frames = np.asarray(group_frames)
    k = uv.shape[3]
    solved = _solve_groups(cameras, uv, conf, group_frames, members, options)
    pts = solved.points.reshape(len(members), k, 3)
    with np.errstate(all="ignore"):
        centres = np.nanmean(pts, axis=1)
    _check_scale(pts, rig, ", ".join(map(str, folders)))
    views_per_group = np.array([len(m) for m in members])
    tracks = _track(group_frames, centres, views_per_group, options.fps, options)
    if not tracks:
        raise DemoFormatError(f"{', '.join(map(str, folders))}: no person could be triangulated in any frame")
    rig_centre = rig.centre()
    sizes = _apparent_sizes(uv, seen, group_frames, members)
    chosen, why = _choose(tracks, rig_centre, options.person, sizes)
    close = _close_frames(chosen, group_frames, centres, options.track_gate_m, synced.num_frames)
    t_total, c = synced.num_frames, len(cameras)
    raw = np.full((t_total, k, 4), np.nan)
    raw[..., 3] = 0.0
    error = np.full((t_total, k), np.nan)
    used = np.zeros((t_total, k, c), dtype=bool)
    view_error = np.full((t_total, k, c), np.nan)
    dropped = np.zeros((t_total, k, c), dtype=bool)
    groups = np.asarray(chosen.groups)
    frames = np.asarray(chosen.frames)
    gi = (groups[:, None] * k + np.arange(k)[None]).ravel()
    final = Triangulated(*(getattr(solved, f.name)[gi] for f in dataclasses.fields(Triangulated)))
    if options.temporal_window:
        prior = neighbour_median(frames, final.points.reshape(len(frames), k, 3), options.temporal_window)
        chosen_members = [members[i] for i in groups]
        final = _solve_groups(cameras, uv, conf, frames, chosen_members, options, prior.reshape(-1, 3))
    raw[frames, :, :3] = final.points.reshape(len(frames), k, 3)
    raw[frames, :, 3] = final.confidence.reshape(len(frames), k)
    raw[np.isnan(raw[..., 0]), 3] = 0.0
    error[frames] = final.error_px.reshape(len(frames), k)
    used[frames] = final.used.reshape(len(frames), k, c)
    view_error[frames] = final.view_error_px.reshape(len(frames), k, c)
    dropped[frames] = final.dropped.reshape(len(frames), k, c)
    pixels = np.zeros((t_total, c, k, 3))
    for cam in range(c):
        file_of = np.full(t_total, -1)
        file_of[synced.slots[cam]] = np.arange(len(synced.slots[cam]))
        for t, g in zip(frames, groups, strict=True):
            person = members[g].get(cam)
            if person is not None and file_of[t] >= 0:
                pixels[t, cam] = views[cam].body[file_of[t], person]
    hand_raw = None
    if any(v.hand is not None for v in views):
        huv, hconf = _normalised(cameras, synced, hand=True)
        hsolved = _solve_groups(cameras, huv, hconf, frames, [members[i] for i in groups], options)
        hand_raw = np.full((t_total, NUM_HAND_KEYPOINTS, 4), np.nan)
        hand_raw[..., 3] = 0.0
        hand_raw[frames, :, :3] = hsolved.points.reshape(len(frames), NUM_HAND_KEYPOINTS, 3)
        hand_raw[frames, :, 3] = hsolved.confidence.reshape(len(frames), NUM_HAND_KEYPOINTS)
        hand_raw[np.isnan(hand_raw[..., 0]), 3] = 0.0
        notes.append(
            f"right hand triangulated where two views saw it: {int((hand_raw[..., 3] > 0).sum())} hand keypoints"
        )
    # the capture starts and ends where the demonstrator is first and last seen
    start, stop = int(frames.min()), int(frames.max()) + 1
    trimmed = (start, t_total - stop)
    raw, error, used, view_error, dropped, pixels = (
        a[start:stop] for a in (raw, error, used, view_error, dropped, pixels)
    )
    hand_raw = None if hand_raw is None else hand_raw[start:stop]
    if any(trimmed):
        notes.append(
            f"{trimmed[0]} frames before the demonstrator is first seen and {trimmed[1]} after the last left out; "
            f"output frame 0 is frame {synced.first_frame + start}"
        )
    source = ", ".join(map(str, folders))
    kp, model, model_notes = to_body25(raw, options.model, source)
    notes += model_notes
    lost = np.ones(stop - start, dtype=bool)
    lost[frames - start] = False
    lost_runs = [(synced.first_frame + start + a, synced.first_frame + start + b) for a, b in _runs(lost)]
    few_cameras = synced.present().sum(axis=0) < options.min_views
    notes.append(f"demonstrator: {why}; {len(tracks)} people tracked in all")
    up = options.up
    if up == "auto":
        up, up_note = detect_up_axis(kp, source)
        notes.append(up_note)
    if lost.any():
        notes.append(
            f"demonstrator not seen by two consistent views in {int(lost.sum())} frames (first {lost_runs[0][0]}..{lost_runs[0][1]}); missing there"
        )
    if close.any():
        a, b = _runs(close)[0]
        notes.append(
            f"another person came within {options.track_gate_m:g} m of the demonstrator in {int(close.sum())} frames "
            f"(first {synced.first_frame + a}..{synced.first_frame + b}); check who was followed there "
            "(possible_switches in the report)"
        )
    notes.append(f"fps {options.fps:g} from the fps option (OpenPose files carry no frame rate)")
    sequence = build_sequence(
        kp,
        fps=options.fps,
        units="m",
        up=up,
        fmt="openpose_multiview",
        files=[str(f) for f in folders] + [rig.source],
        options={
            "min_views": options.min_views,
            "min_confidence": options.min_confidence,
            "max_error_px": options.max_error_px,
            "temporal_window": options.temporal_window,
            "person": options.person,
            "model": options.model,
            "fps": options.fps,
        },
        notes=notes,
        hand_right=hand_raw,
        units_from="the calibration",
    )
    report = _report(
        cameras,
        folders,
        synced,
        tracks,
        chosen,
        why,
        rig_centre,
        error,
        used,
        view_error,
        dropped,
        lost_runs,
        few_cameras,
        options,
        sequence,
        model,
        close,
        trimmed,
        sizes,
        _extents(pts),
    )
    return MultiviewCapture(
        sequence,
        tuple(cameras),
        synced.first_frame + start,
        error,
        used,
        view_error,
        dropped,
        pixels,
        up_rotation(up),
        report,
    )


def _report(
    cameras: Sequence[Camera],
    folders: Sequence[Path],
    synced: SyncedViews,
    tracks: list[_Track],
    chosen: _Track,
    why: str,
    rig_centre: np.ndarray,
    error: np.ndarray,
    used: np.ndarray,
    view_error: np.ndarray,
    dropped: np.ndarray,
    lost_runs: list[tuple[int, int]],
    few_cameras: np.ndarray,
    options: TriangulationOptions,
    sequence: Body25Sequence,
    model: str,
    close: np.ndarray,
    trimmed: tuple[int, int],
    sizes: np.ndarray,
    extents: np.ndarray,
) -> dict[str, Any]:
    """The JSON-ready report: sync, people, views and errors per keypoint and per camera."""
    names = list(model_keypoint_names(model))
    solved = np.isfinite(error)
    per_keypoint = {}
    for j, name in enumerate(names):
        frames_solved = int(solved[:, j].sum())
        per_keypoint[name] = {
            "frames_triangulated": frames_solved,
            "mean_views": round(float(used[solved[:, j], j].sum(-1).mean()), 3) if frames_solved else 0.0,
            "error_px": _stats(error[:, j]),
        }
    per_camera = []
    for ci, (cam, folder) in enumerate(zip(cameras, folders, strict=True)):
        per_camera.append(
            {
                "camera": cam.name,
                "folder": str(folder),
                "points_used": int(used[..., ci].sum()),
                "points_dropped_as_outliers": int(dropped[..., ci].sum()),
                "error_px_used": _stats(np.where(used[..., ci], view_error[..., ci], np.nan)),
                "error_px_dropped": _stats(np.where(dropped[..., ci], view_error[..., ci], np.nan)),
            }
        )
    first = synced.first_frame
    return {
        "frames": int(error.shape[0]),
        "first_frame": first + trimmed[0],
        "fps": options.fps,
        "options": {
            "min_views": options.min_views,
            "min_confidence": options.min_confidence,
            "max_error_px": options.max_error_px,
            "association_px": options.association_px,
            "temporal_window": options.temporal_window,
            "person": options.person,
            "offsets": list(options.offsets) if options.offsets else None,
        },
        "sync": synced.report,
        "frames_dropped": {
            "fewer_than_min_views_cameras": [[first + a, first + b] for a, b in _runs(few_cameras)],
            "demonstrator_lost": [list(r) for r in lost_runs],
            "count": int(sum(b - a + 1 for a, b in lost_runs)),
            "trimmed_before_first_and_after_last_seen": list(trimmed),
        },
        "person": {
            "rule": options.person,
            "chosen": chosen.ident,
            "why": why,
            "frames_present": len(chosen.frames),
            "camera_detections": chosen.views,
            "rig_centre_m": [round(float(v), 4) for v in rig_centre],
            "possible_switches": [[first + a, first + b] for a, b in _runs(close)],
            "tracks": [
                {
                    "id": tr.ident,
                    "frames": [first + tr.frames[0], first + tr.frames[-1]],
                    "frames_present": len(tr.frames),
                    "camera_detections": tr.views,
                    "median_distance_to_rig_centre_m": round(
                        float(np.median(np.linalg.norm(np.array(tr.centres) - rig_centre, axis=1))), 3
                    ),
                    "median_apparent_size": _rounded(_track_median(sizes, tr), 4),
                    "median_extent_m": _rounded(_track_median(extents, tr), 3),
                }
                for tr in tracks
            ],
        },
        "model": model,
        "keypoints": per_keypoint,
        "cameras": per_camera,
        "calibration": describe_rig_cameras(cameras),
        "per_frame": {
            "keypoint_names": names,
            "error_px": np.round(np.nan_to_num(error, nan=-1.0), 2).tolist(),
            "views_bitmask": (used * (1 << np.arange(used.shape[2]))).sum(-1).astype(int).tolist(),
            "note": "error -1: not triangulated; bit c of views_bitmask set when camera c (in 'cameras' order) was used",
        },
        "notes": list(sequence.source.notes),
    }


def _rounded(value: float, digits: int) -> float | None:
    """``value`` rounded for JSON (None for NaN)."""
    return round(value, digits) if np.isfinite(value) else None


def describe_rig_cameras(cameras: Sequence[Camera]) -> list[dict[str, Any]]:
    """Summaries of the matched cameras (name, centre, focal length, size, fisheye)."""
    return describe_rig(Rig(tuple(cameras), ""))
