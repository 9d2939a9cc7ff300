"""Draw BODY25 skeletons and the fitted human arm in Rerun."""

from __future__ import annotations

import numpy as np
import rerun as rr

from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, Body25Sequence
from lerobot_xekbc.viz.palette import HUMAN, SKELETON_COLOR, method_color
from lerobot_xekbc.viz.recording import send_series, set_frame

# OpenPose's BODY25 limb pairs.
BODY25_BONES: tuple[tuple[int, int], ...] = (
    (1, 8),
    (1, 2),
    (1, 5),
    (2, 3),
    (3, 4),
    (5, 6),
    (6, 7),
    (8, 9),
    (9, 10),
    (10, 11),
    (8, 12),
    (12, 13),
    (13, 14),
    (1, 0),
    (0, 15),
    (15, 17),
    (0, 16),
    (16, 18),
    (14, 19),
    (19, 20),
    (14, 21),
    (11, 22),
    (22, 23),
    (11, 24),
)
RIGHT_ARM = (2, 3, 4)
RIGHT_ARM_COLOR = method_color(HUMAN)


def log_skeleton(rec: rr.RecordingStream, entity: str, seq: Body25Sequence) -> None:
    """Keypoints and bones of every frame under ``entity`` (missing keypoints are not drawn)."""
    points = seq.keypoints
    colors = np.tile(np.array(SKELETON_COLOR, dtype=np.uint8), (len(BODY25_NAMES), 1))
    colors[list(RIGHT_ARM)] = RIGHT_ARM_COLOR
    for frame in range(seq.num_frames):
        set_frame(rec, frame, seq.fps)
        present = points[frame, :, 3] > 0
        rec.log(
            f"{entity}/keypoints",
            rr.Points3D(
                points[frame, present, :3],
                colors=colors[present],
                radii=0.012,
                labels=[BODY25_NAMES[i] for i in np.flatnonzero(present)],
                show_labels=False,
            ),
        )
        strips = [points[frame, [a, b], :3] for a, b in BODY25_BONES if present[a] and present[b]]
        rec.log(f"{entity}/bones", rr.LineStrips3D(strips, colors=SKELETON_COLOR, radii=0.005))


def skeleton_points(seq: Body25Sequence, samples: int = 24) -> np.ndarray:
    """The keypoints present at ``samples`` frames spread over ``seq``: where the body goes, for
    framing a view on it."""
    frames = np.unique(np.linspace(0, seq.num_frames - 1, min(samples, seq.num_frames)).round().astype(int))
    points = seq.keypoints[frames]
    return points[points[..., 3] > 0][:, :3]


def log_trail(rec: rr.RecordingStream, entity: str, path: np.ndarray, color: tuple[int, int, int]) -> None:
    """A whole path as one static line strip (NaN points split it)."""
    path = np.asarray(path, dtype=float)
    finite = np.isfinite(path).all(axis=1)
    pieces, current = [], []
    for point, ok in zip(path, finite, strict=True):
        if ok:
            current.append(point)
        elif current:
            pieces.append(np.array(current))
            current = []
    if current:
        pieces.append(np.array(current))
    rec.log(entity, rr.LineStrips3D(pieces, colors=color, radii=0.004), static=True)


def log_joint_angles(
    rec: rr.RecordingStream, entity: str, names: tuple[str, ...], q: np.ndarray, fps: float
) -> None:
    """One degree-valued time series per joint under ``entity/<joint>``."""
    for j, name in enumerate(names):
        send_series(rec, f"{entity}/{name}", np.degrees(q[:, j]), fps)
