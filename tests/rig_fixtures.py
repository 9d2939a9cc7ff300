"""A synthetic camera rig around a known 3D demonstrator, and its files in the formats people have.

Cameras stand on a circle around the demonstrator, looking at the body's centre, with OpenCV lens
distortion; 2D keypoints are the true 3D keypoints projected with ``cv2.projectPoints`` (plus
pixel noise), written as OpenPose 2D JSON, one folder per camera. Calibrations are written from the
format descriptions: OpenPose's OpenCV FileStorage XML (through ``cv2.FileStorage``, extrinsics
relative to the first camera, millimetres), Pose2Sim TOML, a plain JSON and Qualisys' ``.qca.txt``
(camera positions in millimetres, rotations to a camera frame looking along -z with y up,
intrinsics in 1/64 pixel).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

SIZE = (1920, 1080)
K = np.array([[1100.0, 0.0, 955.0], [0.0, 1095.0, 545.0], [0.0, 0.0, 1.0]])
DIST = np.array([-0.21, 0.06, 0.0012, -0.0008, 0.0])


@dataclass(frozen=True)
class RigCamera:
    name: str
    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray  # world to camera
    t: np.ndarray  # metres
    fisheye: bool = False


def look_at(position: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-to-camera R, t of a camera at ``position`` looking at ``target`` (Z-up world, image y down)."""
    z = target - position
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z])
    return rot, -rot @ position


def make_rig(
    target: np.ndarray, count: int = 4, radius: float = 3.2, fisheye: tuple[int, ...] = (), seed: int = 1
) -> list[RigCamera]:
    """``count`` cameras on a circle around ``target``, at slightly different heights and intrinsics."""
    rng = np.random.default_rng(seed)
    cams = []
    for i in range(count):
        angle = np.radians(-60 + 120 * i / max(count - 1, 1))  # a frontal arc facing the demonstrator (+x)
        pos = target + np.array([radius * np.cos(angle), radius * np.sin(angle), 0.3 + 0.2 * i])
        rot, t = look_at(pos, target + rng.normal(0, 0.05, 3))
        k = K.copy()
        k[0, 0] += 20 * i
        k[1, 1] += 20 * i
        dist = np.array([0.05, -0.01, 0.002, -0.0005]) if i in fisheye else DIST * (1 + 0.1 * i)
        cams.append(RigCamera(f"cam{i + 1:02d}", k, dist, rot, t, i in fisheye))
    return cams


def project(cam: RigCamera, points: np.ndarray) -> np.ndarray:
    """(N, 2) pixels of (N, 3) world points through the camera's lens (OpenCV's own projection)."""
    rvec = cv2.Rodrigues(cam.R)[0]
    pts = np.ascontiguousarray(points.reshape(-1, 1, 3), dtype=np.float64)
    if cam.fisheye:
        out = cv2.fisheye.projectPoints(pts, rvec, cam.t, cam.K, cam.dist)[0]
    else:
        out = cv2.projectPoints(pts, rvec, cam.t, cam.K, cam.dist)[0]
    return out.reshape(-1, 2)


def detections(
    cam: RigCamera, points: np.ndarray, rng: np.random.Generator, noise_px: float = 1.0, drop: float = 0.03
) -> np.ndarray:
    """(T, K, 3) 2D keypoints (x, y, confidence) of (T, K, 3) world points (NaN: not detected).

    Points outside the image and a fraction ``drop`` at random are undetected: 0, 0, 0."""
    t, k = points.shape[:2]
    flat = points.reshape(-1, 3)
    ok = np.isfinite(flat).all(axis=1)
    uv = np.zeros((len(flat), 2))
    uv[ok] = project(cam, flat[ok]) + rng.normal(0, noise_px, (int(ok.sum()), 2))
    inside = ok & (uv >= 0).all(axis=1) & (uv[:, 0] < SIZE[0]) & (uv[:, 1] < SIZE[1])
    conf = np.where(inside, rng.uniform(0.55, 0.95, len(flat)), 0.0)  # nothing detected outside the image
    conf[rng.random(len(flat)) < drop] = 0.0
    out = np.concatenate([uv, conf[:, None]], axis=1).reshape(t, k, 3)
    out[out[..., 2] == 0] = 0.0
    return out


def write_camera_folder(
    folder: Path, people_per_frame: list[list[dict]], name_of=None, first_number: int = 0
) -> None:
    """OpenPose 2D JSON files, one per frame; each person a dict of keypoint lists."""
    folder.mkdir(parents=True)
    for i, people in enumerate(people_per_frame):
        number = first_number + i
        name = name_of(number) if name_of else f"{folder.name}_{number:012d}_keypoints.json"
        doc = {
            "version": 1.3,
            "people": [
                {
                    "person_id": [-1],
                    "pose_keypoints_2d": p["body"].ravel().tolist(),
                    "face_keypoints_2d": [],
                    "hand_left_keypoints_2d": [],
                    "hand_right_keypoints_2d": p["hand"].ravel().tolist()
                    if p.get("hand") is not None
                    else [],
                    "pose_keypoints_3d": [],
                }
                for p in people
            ],
        }
        (folder / name).write_text(json.dumps(doc), encoding="utf-8")


def write_toml(path: Path, cams: list[RigCamera]) -> None:
    """Pose2Sim-style TOML: Rodrigues rotations, translations in metres."""
    lines = []
    for cam in cams:
        rvec = cv2.Rodrigues(cam.R)[0].ravel()
        lines += [
            f"[{cam.name}]",
            f'name = "{cam.name}"',
            f"size = [ {SIZE[0]}.0, {SIZE[1]}.0,]",
            "matrix = [ "
            + ", ".join("[ " + ", ".join(repr(float(v)) for v in row) + ",]" for row in cam.K)
            + ",]",
            "distortions = [ " + ", ".join(repr(float(v)) for v in cam.dist[:4]) + ",]",
            "rotation = [ " + ", ".join(repr(float(v)) for v in rvec) + ",]",
            "translation = [ " + ", ".join(repr(float(v)) for v in cam.t) + ",]",
            f"fisheye = {'true' if cam.fisheye else 'false'}",
            "",
        ]
    lines += ["[metadata]", "adjusted = false", "error = 0.0", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def write_json(
    path: Path, cams: list[RigCamera], convention: str = "world_to_camera", units: str = "m"
) -> None:
    """The plain JSON calibration: K, dist, R, t per camera."""
    scale = {"m": 1.0, "mm": 1000.0}[units]
    entries = []
    for cam in cams:
        rot, t = (cam.R, cam.t) if convention == "world_to_camera" else (cam.R.T, -cam.R.T @ cam.t)
        entries.append(
            {
                "name": cam.name,
                "K": cam.K.tolist(),
                "dist": cam.dist.tolist(),
                "R": rot.tolist(),
                "t": (t * scale).tolist(),
                "size": list(SIZE),
                "fisheye": cam.fisheye,
            }
        )
    path.write_text(
        json.dumps({"units": units, "convention": convention, "cameras": entries}), encoding="utf-8"
    )


def write_openpose_xml(folder: Path, cams: list[RigCamera]) -> None:
    """OpenPose camera parameters: ``<name>.xml`` per camera, extrinsics from the first camera, mm."""
    folder.mkdir(parents=True)
    r0, t0 = cams[0].R, cams[0].t
    for cam in cams:
        rot = cam.R @ r0.T
        t = cam.t - rot @ t0
        storage = cv2.FileStorage(str(folder / f"{cam.name}.xml"), cv2.FILE_STORAGE_WRITE)
        storage.write("CameraMatrix", np.hstack([rot, 1000.0 * t[:, None]]))
        storage.write("Intrinsics", cam.K)
        storage.write("Distortion", cam.dist[None, :])
        storage.release()


def write_qualisys(path: Path, cams: list[RigCamera], marker_camera: bool = True) -> None:
    """A Qualisys Track Manager calibration export; with ``marker_camera`` a marker-only camera first."""
    flip = np.diag([1.0, -1.0, -1.0])  # OpenCV's camera frame to Qualisys' (y up, looking along -z)
    lines = ['<?xml version="1.0" encoding="ASCII"?>', '<calibration type="regular">', "  <cameras>"]
    entries = [(c, "Miqus Video") for c in cams]
    if marker_camera:
        entries.insert(0, (cams[0], "Miqus M3"))
    for i, (cam, model) in enumerate(entries):
        rot = flip @ cam.R
        centre = -cam.R.T @ cam.t * 1000.0
        serial = f"marker{i}" if model == "Miqus M3" else cam.name
        pose = " ".join(f'r{a + 1}{b + 1}="{float(rot[a, b])!r}"' for a in range(3) for b in range(3))
        k = cam.K * 64.0
        lines += [
            f'    <camera active="1" serial="{serial}" model="{model}" viewrotation="0">',
            f'      <fov_video left="0" top="0" right="{SIZE[0] - 1}" bottom="{SIZE[1] - 1}"/>',
            f'      <transform x="{float(centre[0])!r}" y="{float(centre[1])!r}" z="{float(centre[2])!r}" {pose}/>',
            f'      <intrinsic focalLengthU="{float(k[0, 0])!r}" focalLengthV="{float(k[1, 1])!r}" centerPointU="{float(k[0, 2])!r}" '
            f'centerPointV="{float(k[1, 2])!r}" radialDistortion1="{float(cam.dist[0])!r}" radialDistortion2="{float(cam.dist[1])!r}" '
            f'radialDistortion3="{float(cam.dist[4] if len(cam.dist) > 4 else 0.0)!r}" '
            f'tangentalDistortion1="{float(cam.dist[2])!r}" tangentalDistortion2="{float(cam.dist[3])!r}"/>',
            "    </camera>",
        ]
    lines += ["  </cameras>", "</calibration>", ""]
    path.write_text("\n".join(lines), encoding="ascii")


RWRIST = 4
WRONG_CAMERA = 1  # its right wrist is detected 90 px off, confidently, in WRONG_FRAMES
WRONG_FRAMES = range(20, 40)
MISSED_CAMERA = 3  # does not detect the demonstrator in MISSED_FRAMES
MISSED_FRAMES = range(10, 15)
SPECTATOR_CAMERAS = (0, 1)
LAST_CAMERA_FIRST_NUMBER = 100  # the last camera's files are named cam04.0100.json, ...


@dataclass(frozen=True)
class Scene:
    folders: list[Path]
    cams: list[RigCamera]
    truth: np.ndarray  # (T, 25, 3) world keypoints of the demonstrator (NaN: missing in the source)
    hand_truth: np.ndarray | None
    offsets: tuple[int, ...]


def scene_points(frames: int, hand: bool = False, fps: float = 30.0) -> tuple[np.ndarray, np.ndarray | None]:
    """The bundled demo's first 3D keypoints (or a 7-DoF synthetic demo's with the right hand)."""
    if hand:
        from lerobot_xekbc.demonstration.synthetic import synthesize_demo

        seq = synthesize_demo("circle", frames, fps, 1.0, 1.70, 0.0, 0, True, 3).sequence
        return seq.keypoints[:, :, :3].copy(), seq.hand_right[:, :, :3].copy()
    from lerobot_xekbc.resources import bundled_demo
    from lerobot_xekbc.skeleton import load_demo

    return load_demo(bundled_demo()).keypoints[:frames, :, :3].copy(), None


def build_scene(
    root: Path,
    frames: int = 48,
    cameras: int = 4,
    hand: bool = False,
    fisheye: tuple[int, ...] = (),
    seed: int = 0,
    body_map=None,
    fps: float = 30.0,
) -> Scene:
    """Write the demonstrator (and a spectator seen by two cameras) as OpenPose 2D folders.

    The demonstrator is not always people[0]; one camera misses them in some frames, another
    confidently detects their right wrist in the wrong place; 3% of keypoints are dropped at random.
    ``body_map`` turns (T, 25, 3) BODY_25 points into another model's order (BODY_25B, COCO).
    """
    rng = np.random.default_rng(seed)
    truth, hand_truth = scene_points(frames, hand, fps)
    target = np.nanmean(truth.reshape(-1, 3), axis=0)
    cams = make_rig(target, cameras, fisheye=fisheye)
    spectator = truth[::-1] + np.array([0.2, 1.7, 0.0])
    folders = []
    for c, cam in enumerate(cams):
        pts = body_map(truth) if body_map else truth
        body = detections(cam, pts, rng)
        if c == WRONG_CAMERA and body_map is None:
            wrong = [t for t in WRONG_FRAMES if t < frames]
            body[wrong, RWRIST, 0] += 90.0
            body[wrong, RWRIST, 2] = 0.9
        hands = detections(cam, hand_truth, rng, drop=0.0) if hand_truth is not None else None
        other = detections(cam, body_map(spectator) if body_map else spectator, rng)
        people = []
        for t in range(frames):
            demonstrator = {"body": body[t], "hand": None if hands is None else hands[t]}
            here = [] if (c == MISSED_CAMERA and t in MISSED_FRAMES) else [demonstrator]
            if c in SPECTATOR_CAMERAS:
                here.insert(0 if t % 2 else len(here), {"body": other[t]})
            people.append(here)
        folder = root / cam.name
        if c == cameras - 1:
            write_camera_folder(
                folder, people, lambda n, name=cam.name: f"{name}.{n:04d}.json", LAST_CAMERA_FIRST_NUMBER
            )
        else:
            write_camera_folder(folder, people)
        folders.append(folder)
    offsets = tuple([0] * (cameras - 1) + [-LAST_CAMERA_FIRST_NUMBER])
    return Scene(folders, cams, truth, hand_truth, offsets)
