"""A known synthetic demonstrator, and raw fixture files written from the format specifications.

The body stands upright with its right arm moving along a known path. Body-local coordinates are
metres, x forward, y left, z up, origin on the floor under MidHip; the world pose is a yaw and a
translation, so the torso frame of every frame is known exactly.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_xekbc.skeleton.body25 import BODY25_NAMES, HAND_NAMES, Body25Sequence, Provenance

FPS = 30.0
FRAMES = 24
UPPER_ARM = 0.30
FOREARM = 0.25
WORLD_YAW_DEG = 35.0
WORLD_TRANSLATION = np.array([1.2, -0.4, 0.05])

STANDING = {
    "Nose": (0.10, 0.0, 1.65),
    "Neck": (0.0, 0.0, 1.50),
    "RShoulder": (0.0, -0.18, 1.50),
    "RElbow": (0.0, -0.18, 1.20),
    "RWrist": (0.0, -0.18, 0.95),
    "LShoulder": (0.0, 0.18, 1.50),
    "LElbow": (0.0, 0.20, 1.20),
    "LWrist": (0.02, 0.22, 0.95),
    "MidHip": (0.0, 0.0, 1.00),
    "RHip": (0.0, -0.10, 1.00),
    "RKnee": (0.02, -0.10, 0.55),
    "RAnkle": (0.0, -0.10, 0.10),
    "LHip": (0.0, 0.10, 1.00),
    "LKnee": (0.02, 0.10, 0.55),
    "LAnkle": (0.0, 0.10, 0.10),
    "REye": (0.08, -0.03, 1.68),
    "LEye": (0.08, 0.03, 1.68),
    "REar": (0.0, -0.07, 1.66),
    "LEar": (0.0, 0.07, 1.66),
    "LBigToe": (0.16, 0.12, 0.02),
    "LSmallToe": (0.13, 0.16, 0.02),
    "LHeel": (-0.05, 0.10, 0.02),
    "RBigToe": (0.16, -0.12, 0.02),
    "RSmallToe": (0.13, -0.16, 0.02),
    "RHeel": (-0.05, -0.10, 0.02),
}

# hand keypoints as (along the forearm, across to the left) offsets from the wrist, metres
# (thumb joints start near the wrist, the other fingers at the knuckles; fingers spread across)
_HAND_OFFSETS = [(0.0, 0.0)] + [
    ((0.02 if finger == 0 else 0.08) + 0.025 * joint, 0.03 - 0.015 * finger)
    for finger in range(5)
    for joint in range(4)
]


def arm_directions(frames: int = FRAMES, fps: float = FPS) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (T, 3) of the right upper arm and forearm in body-local axes."""
    t = np.arange(frames) / fps
    theta = 0.9 + 0.6 * np.sin(2 * np.pi * 0.5 * t)  # forward raise
    phi = 0.2 + 0.15 * np.cos(2 * np.pi * 0.5 * t)  # outward (to -y)
    psi = 0.6 + 0.4 * np.sin(2 * np.pi * 0.7 * t)  # elbow flexion

    def direction(angle: np.ndarray) -> np.ndarray:
        return np.stack([np.sin(angle) * np.cos(phi), -np.sin(phi), -np.cos(angle) * np.cos(phi)], axis=1)

    return direction(theta), direction(theta + psi)


def body_local(frames: int = FRAMES, fps: float = FPS) -> np.ndarray:
    """(T, 25, 3) body-local keypoints: the standing pose with the right arm moving."""
    pts = np.tile(np.array([STANDING[n] for n in BODY25_NAMES]), (frames, 1, 1))
    upper, fore = arm_directions(frames, fps)
    pts[:, 3] = pts[:, 2] + UPPER_ARM * upper
    pts[:, 4] = pts[:, 3] + FOREARM * fore
    return pts


def hand_local(frames: int = FRAMES, fps: float = FPS) -> np.ndarray:
    """(T, 21, 3) body-local right-hand keypoints following the wrist and forearm direction."""
    wrist = body_local(frames, fps)[:, 4]
    _, fore = arm_directions(frames, fps)
    along = np.array([a for a, _ in _HAND_OFFSETS])
    across = np.array([c for _, c in _HAND_OFFSETS])
    return (
        wrist[:, None]
        + along[None, :, None] * fore[:, None]
        + across[None, :, None] * np.array([0.0, 1.0, 0.0])
    )


def world_rotation() -> np.ndarray:
    """World-from-body rotation (a yaw)."""
    return Rotation.from_euler("z", WORLD_YAW_DEG, degrees=True).as_matrix()


def to_world(local: np.ndarray) -> np.ndarray:
    """Body-local points -> world points (metres, Z-up)."""
    return local @ world_rotation().T + WORLD_TRANSLATION


def world_body(frames: int = FRAMES) -> np.ndarray:
    """(T, 25, 3) ground-truth world keypoints."""
    return to_world(body_local(frames))


def world_hand(frames: int = FRAMES) -> np.ndarray:
    """(T, 21, 3) ground-truth world right-hand keypoints."""
    return to_world(hand_local(frames))


def with_confidence(points: np.ndarray, conf: float = 1.0) -> np.ndarray:
    """Append a confidence channel."""
    return np.concatenate([points, np.full(points.shape[:-1] + (1,), conf)], axis=-1)


def synthetic_sequence(frames: int = FRAMES, hand: bool = True) -> Body25Sequence:
    """The ground-truth sequence in the world frame."""
    return Body25Sequence(
        keypoints=with_confidence(world_body(frames), 0.9),
        fps=FPS,
        hand_right=with_confidence(world_hand(frames), 0.8) if hand else None,
        source=Provenance(format="synthetic"),
    )


# --- OpenPose -----------------------------------------------------------------------------------


def camera_from_world(points: np.ndarray, scale: float = 1000.0) -> np.ndarray:
    """World (x forward, y left, z up; m) -> OpenPose/Kinect camera (x right, y down, z forward) in mm."""
    return np.stack([-points[..., 1], -points[..., 2], points[..., 0]], axis=-1) * scale


def openpose_person(
    points: np.ndarray | None,
    person_id: int = -1,
    hand: np.ndarray | None = None,
    pose_2d: np.ndarray | None = None,
) -> dict:
    """One OpenPose person entry; ``points`` (K, 4) x, y, z, score and ``pose_2d`` (K, 3) x, y, score;
    NaN or score-0 points are written as zeros."""

    def flat(arr: np.ndarray | None) -> list:
        if arr is None:
            return []
        arr = np.where(np.isnan(arr), 0.0, arr)
        arr[arr[:, -1] == 0] = 0.0
        return arr.ravel().tolist()

    return {
        "person_id": [person_id],
        "pose_keypoints_2d": flat(pose_2d),
        "face_keypoints_2d": [],
        "hand_left_keypoints_2d": [],
        "hand_right_keypoints_2d": [],
        "pose_keypoints_3d": flat(points),
        "face_keypoints_3d": [],
        "hand_left_keypoints_3d": [],
        "hand_right_keypoints_3d": flat(hand),
    }


def write_openpose_frames(
    folder: Path, people_per_frame: list[list[dict]], prefix: str = "video", numbers: list[int] | None = None
) -> list[Path]:
    """Write one ``<prefix>_<number:012d>_keypoints.json`` per frame, in reverse order on disk."""
    folder.mkdir(parents=True, exist_ok=True)
    numbers = list(range(len(people_per_frame))) if numbers is None else numbers
    paths = []
    for n, people in reversed(list(zip(numbers, people_per_frame, strict=True))):
        path = folder / f"{prefix}_{n:012d}_keypoints.json"
        path.write_text(json.dumps({"version": 1.3, "people": people}))
        paths.append(path)
    return paths[::-1]


def openpose_camera_folder(folder: Path, frames: int = FRAMES, hand: bool = True) -> Path:
    """The synthetic body as OpenPose BODY_25 3D output in a y-down camera frame, millimetres."""
    body = with_confidence(camera_from_world(world_body(frames)), 0.9)
    hands = with_confidence(camera_from_world(world_hand(frames)), 0.8) if hand else [None] * frames
    write_openpose_frames(folder, [[openpose_person(body[i], hand=hands[i])] for i in range(frames)])
    return folder


# --- TRC ----------------------------------------------------------------------------------------


def trc_text(
    names: list[str],
    points: np.ndarray,
    fps: float = FPS,
    units: str = "m",
    *,
    crlf: bool = False,
    blank_line: bool = True,
    trailing_tabs: bool = False,
    short_rows: bool = False,
) -> str:
    """TRC text for (T, M, 3) marker points (NaN -> empty field). ``short_rows`` drops empty fields at the end."""
    frames = len(points)
    lines = [
        "PathFileType\t4\t(X/Y/Z)\tdemo.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{fps:g}\t{fps:g}\t{frames}\t{len(names)}\t{units}\t{fps:g}\t1\t{frames}",
        "Frame#\tTime\t" + "\t\t\t".join(names) + ("\t\t" if trailing_tabs else ""),
        "\t\t" + "\t".join(f"{a}{j + 1}" for j in range(len(names)) for a in "XYZ"),
    ]
    if blank_line:
        lines.append("")
    for i in range(frames):
        cells = ["" if np.isnan(v) else repr(float(v)) for v in points[i].ravel()]
        row = "\t".join([str(i + 1), f"{i / fps:.5f}"] + cells)
        if short_rows:
            row = row.rstrip("\t")
        lines.append(row + ("\t" if trailing_tabs else ""))
    newline = "\r\n" if crlf else "\n"
    return newline.join(lines) + newline


def opensim_from_world(points: np.ndarray) -> np.ndarray:
    """World (x forward, y left, z up) -> OpenSim (X forward, Y up, Z right)."""
    return np.stack([points[..., 0], points[..., 2], -points[..., 1]], axis=-1)


# --- BVH ----------------------------------------------------------------------------------------

# (name, parent, offset in cm in BVH axes: X left, Y up, Z forward, channels); end sites have no channels
MB_HIERARCHY = [
    ("Hips", None, (0, 0, 0), "Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
    ("Spine", "Hips", (0, 20, 0), "Zrotation Xrotation Yrotation"),
    ("Spine1", "Spine", (0, 20, 0), "Zrotation Xrotation Yrotation"),
    ("Neck", "Spine1", (0, 10, 0), "Zrotation Xrotation Yrotation"),
    ("Head", "Neck", (0, 15, 0), "Zrotation Xrotation Yrotation"),
    ("Head_End", "Head", (0, 10, 0), ""),
    ("RightShoulder", "Spine1", (-5, 8, 0), "Zrotation Xrotation Yrotation"),
    ("RightArm", "RightShoulder", (-13, 2, 0), "Yrotation Zrotation Xrotation"),
    ("RightForeArm", "RightArm", (0, -30, 0), "Xrotation Zrotation Yrotation"),
    ("RightHand", "RightForeArm", (0, -25, 0), "Zrotation Xrotation Yrotation"),
    ("RightHand_End", "RightHand", (0, -8, 0), ""),
    ("LeftShoulder", "Spine1", (5, 8, 0), "Zrotation Xrotation Yrotation"),
    ("LeftArm", "LeftShoulder", (13, 2, 0), "Zrotation Xrotation Yrotation"),
    ("LeftForeArm", "LeftArm", (0, -30, 0), "Zrotation Xrotation Yrotation"),
    ("LeftHand", "LeftForeArm", (0, -25, 0), "Zrotation Xrotation Yrotation"),
    ("LeftHand_End", "LeftHand", (0, -8, 0), ""),
    ("RightUpLeg", "Hips", (-10, 0, 0), "Zrotation Xrotation Yrotation"),
    ("RightLeg", "RightUpLeg", (0, -45, 0), "Zrotation Xrotation Yrotation"),
    ("RightFoot", "RightLeg", (0, -45, 0), "Zrotation Xrotation Yrotation"),
    ("RightToeBase", "RightFoot", (0, -8, 13), "Zrotation Xrotation Yrotation"),
    ("RightToe_End", "RightToeBase", (0, 0, 5), ""),
    ("LeftUpLeg", "Hips", (10, 0, 0), "Zrotation Xrotation Yrotation"),
    ("LeftLeg", "LeftUpLeg", (0, -45, 0), "Zrotation Xrotation Yrotation"),
    ("LeftFoot", "LeftLeg", (0, -45, 0), "Zrotation Xrotation Yrotation"),
    ("LeftToeBase", "LeftFoot", (0, -8, 13), "Zrotation Xrotation Yrotation"),
    ("LeftToe_End", "LeftToeBase", (0, 0, 5), ""),
]
MAX_RENAME = {
    "Spine": "Chest",
    "Spine1": "Chest2",
    "RightShoulder": "RightCollar",
    "RightArm": "RightShoulder",
    "RightForeArm": "RightElbow",
    "RightHand": "RightWrist",
    "LeftShoulder": "LeftCollar",
    "LeftArm": "LeftShoulder",
    "LeftForeArm": "LeftElbow",
    "LeftHand": "LeftWrist",
    "RightUpLeg": "RightHip",
    "RightLeg": "RightKnee",
    "RightFoot": "RightAnkle",
    "RightToeBase": "RightToe",
    "LeftUpLeg": "LeftHip",
    "LeftLeg": "LeftKnee",
    "LeftFoot": "LeftAnkle",
    "LeftToeBase": "LeftToe",
}


def max_hierarchy() -> list:
    """The same skeleton under 3ds Max-style names (renamed in one pass: RightShoulder -> RightCollar)."""
    return [(MAX_RENAME.get(n, n), MAX_RENAME.get(p, p) if p else None, o, c) for n, p, o, c in MB_HIERARCHY]


def bvh_motion(frames: int = FRAMES) -> np.ndarray:
    """(T, channels) smooth motion for MB_HIERARCHY (and max_hierarchy, same channel layout):
    the root walks and turns, the right shoulder and elbow move, the other joints are still."""
    t = np.arange(frames) / FPS
    columns = []
    for name, _parent, _offset, channels in MB_HIERARCHY:
        for c, channel in enumerate(channels.split()):
            if channel.endswith("position"):
                columns.append({"X": 10 * t + 3, "Y": 100 + 2 * np.sin(4 * t), "Z": -20 * t}[channel[0]])
            elif name == "Hips":
                columns.append(15 * np.sin(2 * t + c) + (40 if channel == "Yrotation" else 0))
            elif name == "RightArm":
                columns.append(30 * np.sin(3 * t + c) + 10 * c)
            elif name == "RightForeArm":
                columns.append(-40 + 20 * np.sin(5 * t + c))
            else:
                columns.append(np.zeros_like(t))
    return np.stack(columns, axis=1)


def bvh_text(hierarchy: list, motion: np.ndarray, frame_time: float = 1 / FPS) -> str:
    """BVH text for a hierarchy list and (T, channels) motion values."""
    children: dict[str | None, list] = {}
    for entry in hierarchy:
        children.setdefault(entry[1], []).append(entry)
    lines = ["HIERARCHY"]

    def emit(entry: tuple, depth: int) -> None:
        name, parent, offset, channels = entry
        pad = "  " * depth
        head = "End Site" if not channels else ("ROOT " if parent is None else "JOINT ") + name
        lines.extend([pad + head, pad + "{", pad + "  OFFSET " + " ".join(f"{v:.6f}" for v in offset)])
        if channels:
            lines.append(pad + f"  CHANNELS {len(channels.split())} {channels}")
        for child in children.get(name, []):
            emit(child, depth + 1)
        lines.append(pad + "}")

    for root in children[None]:
        emit(root, 0)
    lines += ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {frame_time!r}"]
    lines += [" ".join(repr(float(v)) for v in row) for row in motion]
    return "\n".join(lines) + "\n"


def bvh_positions(hierarchy: list, motion: np.ndarray) -> dict[str, np.ndarray]:
    """Ground-truth global positions (T, 3) per joint in BVH units and axes, via scipy rotations."""
    pos: dict[str, np.ndarray] = {}
    rot: dict[str, Rotation] = {}
    col = 0
    for name, parent, offset, channels in hierarchy:
        names = channels.split()
        values = motion[:, col : col + len(names)]
        col += len(names)
        trans = np.tile(np.asarray(offset, float), (len(motion), 1))
        order = "".join(c[0] for c in names if c.endswith("rotation"))
        angles = values[:, [i for i, c in enumerate(names) if c.endswith("rotation")]]
        for i, c in enumerate(names):
            if c.endswith("position"):
                trans[:, "XYZ".index(c[0])] += values[:, i]
        local = Rotation.from_euler(order, angles, degrees=True) if order else Rotation.identity(len(motion))
        if parent is None:
            pos[name], rot[name] = trans, local
        else:
            pos[name] = pos[parent] + rot[parent].apply(trans)
            rot[name] = rot[parent] * local
    return pos


def world_from_bvh(points_cm: np.ndarray) -> np.ndarray:
    """BVH Y-up centimetres -> world Z-up metres by the reader's documented rotation (x, -z, y)."""
    return np.stack([points_cm[..., 0], -points_cm[..., 2], points_cm[..., 1]], axis=-1) / 100.0


# --- Azure Kinect -------------------------------------------------------------------------------

AZURE_NAMES = [
    "PELVIS",
    "SPINE_NAVEL",
    "SPINE_CHEST",
    "NECK",
    "CLAVICLE_LEFT",
    "SHOULDER_LEFT",
    "ELBOW_LEFT",
    "WRIST_LEFT",
    "HAND_LEFT",
    "HANDTIP_LEFT",
    "THUMB_LEFT",
    "CLAVICLE_RIGHT",
    "SHOULDER_RIGHT",
    "ELBOW_RIGHT",
    "WRIST_RIGHT",
    "HAND_RIGHT",
    "HANDTIP_RIGHT",
    "THUMB_RIGHT",
    "HIP_LEFT",
    "KNEE_LEFT",
    "ANKLE_LEFT",
    "FOOT_LEFT",
    "HIP_RIGHT",
    "KNEE_RIGHT",
    "ANKLE_RIGHT",
    "FOOT_RIGHT",
    "HEAD",
    "NOSE",
    "EYE_LEFT",
    "EAR_LEFT",
    "EYE_RIGHT",
    "EAR_RIGHT",
]
AZURE_FROM_BODY = {
    "PELVIS": "MidHip",
    "NECK": "Neck",
    "SHOULDER_LEFT": "LShoulder",
    "ELBOW_LEFT": "LElbow",
    "WRIST_LEFT": "LWrist",
    "SHOULDER_RIGHT": "RShoulder",
    "ELBOW_RIGHT": "RElbow",
    "WRIST_RIGHT": "RWrist",
    "HIP_LEFT": "LHip",
    "KNEE_LEFT": "LKnee",
    "ANKLE_LEFT": "LAnkle",
    "FOOT_LEFT": "LBigToe",
    "HIP_RIGHT": "RHip",
    "KNEE_RIGHT": "RKnee",
    "ANKLE_RIGHT": "RAnkle",
    "FOOT_RIGHT": "RBigToe",
    "NOSE": "Nose",
    "EYE_LEFT": "LEye",
    "EAR_LEFT": "LEar",
    "EYE_RIGHT": "REye",
    "EAR_RIGHT": "REar",
}
AZURE_FROM_HAND = {"HAND_RIGHT": "MiddleMCP", "HANDTIP_RIGHT": "MiddleTip", "THUMB_RIGHT": "ThumbTip"}


def azure_joints_world(frames: int = FRAMES) -> np.ndarray:
    """(T, 32, 3) world positions of the 32 Azure joints of the synthetic body."""
    body, hand = world_body(frames), world_hand(frames)
    out = np.zeros((frames, len(AZURE_NAMES), 3))
    for j, name in enumerate(AZURE_NAMES):
        if name in AZURE_FROM_BODY:
            out[:, j] = body[:, BODY25_NAMES.index(AZURE_FROM_BODY[name])]
        elif name in AZURE_FROM_HAND:
            out[:, j] = hand[:, HAND_NAMES.index(AZURE_FROM_HAND[name])]
        else:  # spine, clavicles, head, left hand: somewhere on the torso
            out[:, j] = body[:, 1] + to_world(np.array([0.0, 0.01 * j, -0.02 * j])) - to_world(np.zeros(3))
    return out


def azure_document(
    frames: int = FRAMES, extra_body_offset_m: float | None = None, drop_frames: tuple[int, ...] = ()
) -> dict:
    """An offline_processor-style document; optionally a second, smaller-looking body far away."""
    cam = camera_from_world(azure_joints_world(frames))
    out_frames = []
    for i in range(frames):
        if i in drop_frames:
            continue
        bodies = [
            {
                "body_id": 1,
                "joint_positions": cam[i].tolist(),
                "joint_orientations": [[1.0, 0.0, 0.0, 0.0]] * len(AZURE_NAMES),
            }
        ]
        if extra_body_offset_m is not None:
            shrunk = (
                (cam[i] - cam[i].mean(axis=0)) * 0.5
                + cam[i].mean(axis=0)
                + [extra_body_offset_m * 1000, 0, 0]
            )
            bodies.insert(
                0,
                {
                    "body_id": 7,
                    "joint_positions": shrunk.tolist(),
                    "joint_orientations": [[1.0, 0.0, 0.0, 0.0]] * len(AZURE_NAMES),
                },
            )
        out_frames.append(
            {
                "frame_id": i,
                "timestamp_usec": 1_000_000 + i * 33_333,
                "num_bodies": len(bodies),
                "bodies": bodies,
            }
        )
    bones = [["PELVIS", "SPINE_NAVEL"], ["SPINE_NAVEL", "SPINE_CHEST"], ["SPINE_CHEST", "NECK"]]
    return {
        "k4abt_sdk_version": "1.1.2",
        "source_file": "demo.mkv",
        "joint_names": AZURE_NAMES,
        "bone_list": bones,
        "frames": out_frames,
    }
