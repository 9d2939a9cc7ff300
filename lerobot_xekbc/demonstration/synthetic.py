"""Synthetic demonstrations: a standing person's right arm tracing a path, as BODY25 keypoints.

The hand path is given in the torso frame; the elbow is placed on its swivel circle with a natural
coordination (elbow low and slightly out, rising as the hand rises), the joint angles of the human
arm model follow in closed form, and the keypoints come from the model's forward kinematics. The
truth (joint angles, segment lengths) is returned with the sequence, so readers and the joint-angle
fit can be checked against it. Pose-estimation jitter and dropped keypoints are optional. With
``both_arms`` the left arm traces the mirror image of the right arm's path (mirrored across the
body's sagittal plane, so a circle is drawn the other way round) with the mirrored joint angles:
the right arm's truth is the left arm's too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_xekbc.kinematics.human_arm import HumanArmSpec, human_arm_model
from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, HAND_NAMES, Body25Sequence, Keypoint, Provenance

MOTIONS = ("circle", "circle_cw", "line", "figure8")
DEFAULT_HEIGHT_M = 1.70
# Centre and size of every hand path, as fractions of the arm's reach (upper arm + forearm): ahead
# of the shoulder, a little toward the midline and below shoulder height.
PATH_CENTRE = np.array([0.83, -0.04, -0.16])
PATH_SIZE = 0.22

# Body keypoints in the torso frame (origin right shoulder, x forward, y left, z up), as fractions of
# body height, for a person standing upright with the left arm hanging. The body is symmetric about
# its sagittal plane y = SAGITTAL_Y (times the height), halfway between the shoulders.
SAGITTAL_Y = 0.106
_BODY_LAYOUT = {
    "Nose": (0.055, 0.106, 0.135),
    "Neck": (0.0, 0.106, 0.035),
    "LShoulder": (0.0, 0.212, 0.0),
    "LElbow": (0.0, 0.225, -0.186),
    "LWrist": (0.02, 0.225, -0.332),
    "MidHip": (0.0, 0.106, -0.29),
    "RHip": (0.0, 0.047, -0.29),
    "LHip": (0.0, 0.165, -0.29),
    "RKnee": (0.01, 0.05, -0.535),
    "LKnee": (0.01, 0.162, -0.535),
    "RAnkle": (0.0, 0.052, -0.77),
    "LAnkle": (0.0, 0.16, -0.77),
    "REye": (0.045, 0.088, 0.155),
    "LEye": (0.045, 0.124, 0.155),
    "REar": (0.0, 0.065, 0.145),
    "LEar": (0.0, 0.147, 0.145),
    "LBigToe": (0.13, 0.17, -0.79),
    "LSmallToe": (0.11, 0.2, -0.79),
    "LHeel": (-0.03, 0.16, -0.79),
    "RBigToe": (0.13, 0.042, -0.79),
    "RSmallToe": (0.11, 0.012, -0.79),
    "RHeel": (-0.03, 0.052, -0.79),
}
# Right-hand keypoints in the palm frame (x along the hand, y toward the thumb for a palm-down right
# hand), as fractions of the wrist-to-middle-knuckle length.
_HAND_LAYOUT = {
    "Wrist": (0, 0, 0),
    "ThumbCMC": (0.25, 0.3, -0.1),
    "ThumbMCP": (0.45, 0.5, -0.1),
    "ThumbIP": (0.65, 0.6, -0.1),
    "ThumbTip": (0.85, 0.68, -0.1),
    "IndexMCP": (0.95, 0.27, 0),
    "IndexPIP": (1.4, 0.3, 0),
    "IndexDIP": (1.65, 0.31, 0),
    "IndexTip": (1.85, 0.32, 0),
    "MiddleMCP": (1.0, 0, 0),
    "MiddlePIP": (1.5, 0, 0),
    "MiddleDIP": (1.78, 0, 0),
    "MiddleTip": (2.0, 0, 0),
    "RingMCP": (0.93, -0.24, 0),
    "RingPIP": (1.4, -0.26, 0),
    "RingDIP": (1.65, -0.27, 0),
    "RingTip": (1.85, -0.28, 0),
    "PinkyMCP": (0.85, -0.45, 0),
    "PinkyPIP": (1.2, -0.5, 0),
    "PinkyDIP": (1.4, -0.52, 0),
    "PinkyTip": (1.55, -0.54, 0),
}


@dataclass(frozen=True)
class SyntheticDemo:
    """A synthesised sequence and the truth it was made from."""

    sequence: Body25Sequence
    q: np.ndarray  # (T, dof) true joint angles of the human arm model
    spec: HumanArmSpec  # true segment lengths
    hand_path: np.ndarray  # (T, 3) the arm tip (wrist, or middle knuckle for 7 DoF) in the torso frame
    world_from_torso: np.ndarray  # (T, 4, 4)


def _speed_profile(u: np.ndarray, laps: float, variation: float) -> np.ndarray:
    """Phase in [0, 1] with a speed that varies by +-variation over each lap (smooth, monotone)."""
    return u - variation * np.sin(2 * np.pi * laps * u) / (2 * np.pi * laps)


def hand_path(motion: str, frames: int, laps: float, reach: float) -> np.ndarray:
    """Wrist targets (frames, 3) in the torso frame for a named motion, sized by the arm's reach."""
    if motion not in MOTIONS:
        raise ValueError(f"unknown motion '{motion}'; choose one of {', '.join(MOTIONS)}")
    u = np.linspace(0.0, 1.0, frames, endpoint=False)
    phase = 2 * np.pi * laps * _speed_profile(u, laps, 0.3)
    centre = reach * PATH_CENTRE
    size = PATH_SIZE * reach
    if motion == "circle":  # counter-clockwise seen by the demonstrator, starting at the top
        offset = np.column_stack((0.05 * np.sin(phase), -np.sin(phase), np.cos(phase)))
    elif motion == "circle_cw":  # the same circle the other way round, from the same point
        offset = np.column_stack((0.05 * np.sin(phase), np.sin(phase), np.cos(phase)))
    elif motion == "figure8":
        offset = np.column_stack((0.05 * np.sin(phase), np.sin(phase), 0.6 * np.sin(2 * phase)))
    else:
        offset = np.column_stack((0.1 * np.sin(phase), np.sin(phase), 0.5 * np.sin(phase)))
    return centre + size * offset


def _elbow_positions(wrist: np.ndarray, spec: HumanArmSpec, centre_z: float, size: float) -> np.ndarray:
    """Elbow on its swivel circle about the shoulder-wrist line: low, a little out, rising with the hand."""
    distance = np.linalg.norm(wrist, axis=1)
    axis = wrist / distance[:, None]
    along = (spec.upper_arm**2 - spec.forearm**2 + distance**2) / (2 * distance)
    radius = np.sqrt(np.clip(spec.upper_arm**2 - along**2, 0.0, None))
    down = np.array([0.0, 0.0, -1.0]) - axis[:, 2:3] * axis
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    out = np.cross(axis, down)
    out *= np.sign(-out[:, 1:2])  # toward -y: away from the body for the right arm
    swivel = 0.35 + 0.3 * (wrist[:, 2] - centre_z) / size
    return along[:, None] * axis + radius[:, None] * (
        np.cos(swivel)[:, None] * down + np.sin(swivel)[:, None] * out
    )


def _arm_angles(elbow: np.ndarray, wrist: np.ndarray) -> np.ndarray:
    """5-DoF angles (shoulder roll 0) that put the elbow and wrist of the model at the given points."""
    u = elbow / np.linalg.norm(elbow, axis=1, keepdims=True)
    yaw = np.arcsin(u[:, 1])
    pitch = np.arctan2(-u[:, 2], u[:, 0])
    fore = wrist - elbow
    fore /= np.linalg.norm(fore, axis=1, keepdims=True)
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    # forearm direction in the upper-arm frame: (Ry(pitch) Rz(yaw))^T f
    fx = cy * (cp * fore[:, 0] - sp * fore[:, 2]) + sy * fore[:, 1]
    fy = -sy * (cp * fore[:, 0] - sp * fore[:, 2]) + cy * fore[:, 1]
    fz = sp * fore[:, 0] + cp * fore[:, 2]
    flexion = np.arccos(np.clip(fx, -1, 1))
    humeral = np.arctan2(fz, fy)
    return np.column_stack((np.zeros(len(u)), pitch, yaw, humeral, flexion))


def _mirrored(point: np.ndarray, height: float) -> np.ndarray:
    """A torso-frame point's mirror image across the body's sagittal plane."""
    return np.array([point[0], 2.0 * SAGITTAL_Y * height - point[1], point[2]])


def _world_poses(frames: int, fps: float, rng: np.random.Generator) -> np.ndarray:
    """World-from-torso transforms of a person standing 2 m in front of the origin, swaying slightly."""
    t = np.arange(frames) / fps
    sway = 0.012 * np.sin(2 * np.pi * 0.23 * t + rng.uniform(0, 2 * np.pi))
    heading = 0.35 + np.radians(1.5) * np.sin(2 * np.pi * 0.17 * t)
    poses = np.zeros((frames, 4, 4))
    c, s = np.cos(heading), np.sin(heading)
    poses[:, 0, 0], poses[:, 0, 1], poses[:, 1, 0], poses[:, 1, 1], poses[:, 2, 2] = c, -s, s, c, 1.0
    poses[:, :3, 3] = np.column_stack((2.0 + sway, 0.4 + 0.5 * sway, np.full(frames, 1.42)))
    poses[:, 3, 3] = 1.0
    return poses


def synthesize_demo(
    motion: str = "circle",
    frames: int = 300,
    fps: float = 30.0,
    laps: float = 2.0,
    height: float = DEFAULT_HEIGHT_M,
    jitter_m: float = 0.006,
    dropped: int = 4,
    with_hand: bool = False,
    seed: int = 0,
    both_arms: bool = False,
) -> SyntheticDemo:
    """A deterministic demonstration (same arguments, same result).

    ``jitter_m``: standard deviation of the Gaussian pose-estimation noise on every keypoint;
    ``dropped``: number of short runs (1-3 frames) of missing keypoints, some on the right arm.
    With ``with_hand`` the 7-DoF arm is used and right-hand keypoints are written. With
    ``both_arms`` the left arm moves too, the mirror image of the right (no left-hand keypoints:
    the capture format's readers carry the right hand only); the random draws are the same, so
    the right arm's keypoints equal those of the same demo without it.
    """
    if frames < 2:
        raise ValueError("a demonstration needs at least 2 frames")
    rng = np.random.default_rng(seed)
    spec = HumanArmSpec(0.186 * height, 0.146 * height, 0.049 * height, dof=7 if with_hand else 5)
    reach = spec.upper_arm + spec.forearm
    wrist = hand_path(motion, frames, laps, reach)
    elbow = _elbow_positions(wrist, spec, PATH_CENTRE[2] * reach, PATH_SIZE * reach)
    q = _arm_angles(elbow, wrist)
    if with_hand:
        t = np.arange(frames) / fps
        wrist_angles = np.column_stack(
            (0.35 * np.sin(2 * np.pi * t / 3.1), 0.12 * np.sin(2 * np.pi * t / 4.3 + 1.0))
        )
        q = np.column_stack((q, wrist_angles))
    model = human_arm_model(spec)
    q = model.clip(q)
    torso_points = np.array(
        [[v * height for v in _BODY_LAYOUT.get(name, (0.0, 0.0, 0.0))] for name in BODY25_NAMES]
    )
    body = np.repeat(torso_points[None], frames, axis=0)
    hand = np.full((frames, len(HAND_NAMES), 3), np.nan) if with_hand else None
    palm = np.array([_HAND_LAYOUT[name] for name in HAND_NAMES]) * spec.hand
    tips = np.zeros((frames, 3))
    for i, qt in enumerate(q):
        origins = model.joint_origins(qt)
        body[i, Keypoint.RShoulder] = origins[0]
        body[i, Keypoint.RElbow] = origins[3]
        body[i, Keypoint.RWrist] = origins[5]
        if both_arms:
            for side, point in (("Shoulder", origins[0]), ("Elbow", origins[3]), ("Wrist", origins[5])):
                body[i, Keypoint[f"L{side}"]] = _mirrored(point, height)
        tips[i] = origins[-1]
        if hand is not None:
            pose = model.fk(qt)
            hand[i] = origins[5] + palm @ pose.rotation.T
    world = _world_poses(frames, fps, rng)

    def to_world(points: np.ndarray) -> np.ndarray:
        return np.einsum("tij,tkj->tki", world[:, :3, :3], points) + world[:, None, :3, 3]

    keypoints = np.concatenate((to_world(body), rng.uniform(0.55, 0.95, (frames, 25, 1))), axis=2)
    hand_kp = None
    if hand is not None:
        hand_kp = np.concatenate(
            (to_world(hand), rng.uniform(0.5, 0.9, (frames, len(HAND_NAMES), 1))), axis=2
        )
    if jitter_m > 0:
        keypoints[..., :3] += rng.normal(0.0, jitter_m, keypoints[..., :3].shape)
        if hand_kp is not None:
            hand_kp[..., :3] += rng.normal(0.0, jitter_m / 2, hand_kp[..., :3].shape)
    drop_names = ("RWrist", "RElbow", "Nose", "LWrist", "REar", "RWrist", "LAnkle", "RElbow")
    notes = [
        f"synthetic {motion}: {laps:g} laps in {frames / fps:g} s, height {height} m, jitter {jitter_m} m, seed {seed}"
    ]
    for k in range(dropped):
        name = drop_names[k % len(drop_names)]
        length = int(rng.integers(1, 4))
        start = int(rng.integers(5, frames - 5 - length)) if frames > 14 else 0
        keypoints[start : start + length, Keypoint[name]] = [np.nan, np.nan, np.nan, 0.0]
        notes.append(f"{name} dropped in frames {start}..{start + length - 1}")
    options = {
        "motion": motion,
        "frames": frames,
        "fps": fps,
        "laps": laps,
        "height": height,
        "jitter_m": jitter_m,
        "dropped": dropped,
        "with_hand": with_hand,
        "seed": seed,
    }
    if both_arms:
        options["both_arms"] = True
        notes[0] += ", both arms (the left the mirror image of the right)"
    sequence = Body25Sequence(keypoints, fps, hand_kp, Provenance("synthetic", (), options, tuple(notes)))
    return SyntheticDemo(sequence, q, spec, tips, world)
