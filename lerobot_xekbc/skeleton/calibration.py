"""Camera calibrations for multi-view triangulation: OpenPose XML, Pose2Sim / anipose TOML, plain JSON,
Qualisys ``.qca.txt``.

Every reader returns a :class:`Rig` in one convention: extrinsics map world to camera
(``x_cam = R @ x_world + t``, OpenCV's), translations in **metres**, intrinsics ``K`` in pixels,
OpenCV distortion coefficients (k1, k2, p1, p2[, k3, ...]) or, for fisheye cameras, the four
``cv2.fisheye`` coefficients (k1..k4). The world frame is the calibration's own (OpenPose: the
first camera's; its up axis is found later from the skeleton).

Units of translations: OpenPose's XML files carry none and its examples are in millimetres, so XML
defaults to ``mm``; Pose2Sim / anipose TOML write metres (default ``m``); JSON states ``units``
(default ``m``); Qualisys Track Manager writes millimetres (default ``mm``). ``units=`` overrides
the default; what was taken is in :attr:`Rig.notes`.
"""

from __future__ import annotations

import json
import re
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import UNIT_SCALES, normalise_units

ROTATION_TOLERANCE = 1e-3
"""Largest |R^T R - I| entry and |det R - 1| accepted for a rotation matrix."""
_DISTORTION_COUNTS = (0, 4, 5, 8, 12, 14)


class CalibrationError(DemoFormatError):
    """A camera calibration file cannot be used: malformed, inconsistent, or not matching the views."""


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera: intrinsics ``K`` (3x3, px), distortion, world-to-camera ``R``, ``t`` (m)."""

    name: str
    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    size: tuple[int, int] | None = None  # image width, height in pixels, when the file states it
    fisheye: bool = False

    @property
    def focal(self) -> float:
        """Mean focal length in pixels (turns normalised-plane errors into pixels)."""
        return float((self.K[0, 0] + self.K[1, 1]) / 2)

    @property
    def centre(self) -> np.ndarray:
        """The camera's optical centre in world coordinates (m)."""
        return -self.R.T @ self.t

    @property
    def extrinsics(self) -> np.ndarray:
        """3x4 [R | t], the projection matrix in normalised (undistorted) image coordinates."""
        return np.hstack([self.R, self.t[:, None]])


@dataclass(frozen=True, eq=False)
class Rig:
    """The cameras of one calibration, in file order, and how the file was read."""

    cameras: tuple[Camera, ...]
    source: str
    notes: tuple[str, ...] = field(default=())
    units: str = "m"  # the unit the file's translations were read in (they are stored in metres)

    @property
    def names(self) -> list[str]:
        """Camera names in file order."""
        return [c.name for c in self.cameras]

    def centre(self) -> np.ndarray:
        """The point nearest (least squares) to every camera's optical axis: where the rig looks."""
        a, b = np.zeros((3, 3)), np.zeros(3)
        for cam in self.cameras:
            axis = cam.R[2]  # optical axis (camera z) in world coordinates
            proj = np.eye(3) - np.outer(axis, axis)
            a += proj
            b += proj @ cam.centre
        if np.linalg.cond(a) > 1e8:  # parallel axes: fall back to the mean of the centres
            return np.mean([c.centre for c in self.cameras], axis=0)
        return np.linalg.solve(a, b)


# --- checks ------------------------------------------------------------------------------------


def _matrix(value: Any, shape: tuple[int, ...], source: str, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(f"{source}: {where} must be numbers, got {value!r:.80}") from None
    if arr.shape != shape and arr.size == int(np.prod(shape)):
        arr = arr.reshape(shape)
    if arr.shape != shape:
        raise CalibrationError(
            f"{source}: {where} must have shape {'x'.join(map(str, shape))}, got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise CalibrationError(f"{source}: {where} holds a non-finite value")
    return arr


def _rotation(value: Any, source: str, where: str) -> np.ndarray:
    """A 3x3 rotation from a matrix or a Rodrigues vector; refuses anything that is not a rotation."""
    arr = np.asarray(value, dtype=np.float64) if _numeric(value) else None
    if arr is None:
        raise CalibrationError(f"{source}: {where} must be a 3x3 matrix or a Rodrigues vector of 3 numbers")
    if arr.size == 3:
        import cv2

        rvec = _matrix(arr, (3,), source, where)
        return cv2.Rodrigues(rvec)[0]
    rot = _matrix(arr, (3, 3), source, where)
    ortho = float(np.abs(rot.T @ rot - np.eye(3)).max())
    det = float(np.linalg.det(rot))
    if ortho > ROTATION_TOLERANCE or abs(det - 1) > ROTATION_TOLERANCE:
        what = "a reflection (det -1)" if det < 0 else f"|R^T R - I| up to {ortho:.3g}, det {det:.4g}"
        raise CalibrationError(f"{source}: {where} is not a rotation matrix ({what})")
    u, _, vt = np.linalg.svd(rot)  # re-orthonormalise rounding error away
    return u @ vt


def _numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return True


def _camera(
    name: str,
    K: Any,
    dist: Any,
    R: Any,
    t: Any,
    scale: float,
    source: str,
    size: Any = None,
    fisheye: bool = False,
) -> Camera:
    """A checked camera; ``scale`` is metres per file unit of ``t``."""
    where = f"camera {name!r}"
    k = _matrix(K, (3, 3), source, f"{where} intrinsics")
    if not (k[0, 0] > 0 and k[1, 1] > 0) or abs(k[2, 2] - 1) > 1e-6 or np.abs(k[2, :2]).max() > 1e-9:
        raise CalibrationError(
            f"{source}: {where} intrinsics must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, got "
            f"{np.round(k, 3).tolist()}"
        )
    try:
        d = np.asarray([] if dist is None else dist, dtype=np.float64).ravel()
    except (TypeError, ValueError, OverflowError):
        raise CalibrationError(
            f"{source}: {where} distortion must be a list of numbers, got {dist!r:.80}"
        ) from None
    allowed = (4,) if fisheye else _DISTORTION_COUNTS
    if d.size not in allowed or not np.isfinite(d).all():
        raise CalibrationError(
            f"{source}: {where} distortion has {d.size} coefficients; "
            + ("fisheye takes 4 (k1..k4)" if fisheye else "OpenCV takes 0, 4, 5, 8, 12 or 14")
        )
    rot = _rotation(R, source, f"{where} rotation")
    trans = _matrix(t, (3,), source, f"{where} translation") * scale
    wh = None
    if size is not None:
        s = _matrix(size, (2,), source, f"{where} size")
        if not (s > 0).all():
            raise CalibrationError(f"{source}: {where} size must be positive width, height; got {s.tolist()}")
        wh = (int(round(s[0])), int(round(s[1])))
    return Camera(name, k, d, rot, trans, wh, bool(fisheye))


def _scale(units: str | None, default: str, source: str) -> tuple[float, str]:
    try:
        key = normalise_units(units or default)
    except DemoFormatError as err:
        raise CalibrationError(f"{source}: {err}") from None
    if key == "auto":
        key = default
    if key not in UNIT_SCALES:
        raise CalibrationError(f"{source}: unknown units {units!r}")
    return UNIT_SCALES[key], key


def _rig(cameras: list[Camera], source: str, notes: list[str], units: str) -> Rig:
    if not cameras:
        raise CalibrationError(f"{source}: no cameras found")
    names = [c.name for c in cameras]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise CalibrationError(f"{source}: camera name(s) {', '.join(dupes)} appear more than once")
    return Rig(tuple(cameras), source, tuple(notes), units)


# --- readers -----------------------------------------------------------------------------------


def _read_xml_camera(path: Path, scale: float) -> Camera:
    import cv2

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"{path}: not a readable XML file ({exc})") from None
    if "<opencv_storage>" not in text:
        raise CalibrationError(f"{path}: not an OpenCV FileStorage XML file (no <opencv_storage>)")
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_XML)
    except (cv2.error, SystemError) as exc:  # SystemError: OpenCV's parser failing inside the binding
        reason = (str(exc).strip().splitlines() or ["unreadable"])[-1]
        raise CalibrationError(f"{path}: OpenCV cannot parse it as FileStorage XML ({reason})") from None
    try:
        values = {}
        for key in ("CameraMatrix", "Intrinsics", "Distortion"):
            try:
                node = storage.getNode(key)
                mat = None if node.empty() else node.mat()
            except (cv2.error, SystemError):
                mat = None
            if mat is None:
                raise CalibrationError(f"{path}: field {key} is missing or not an opencv-matrix")
            values[key] = mat
    finally:
        storage.release()
    extr = _matrix(values["CameraMatrix"], (3, 4), str(path), "CameraMatrix")
    return _camera(
        path.stem, values["Intrinsics"], values["Distortion"], extr[:, :3], extr[:, 3], scale, str(path)
    )


def read_openpose_calibration(path: str | Path, *, units: str | None = None) -> Rig:
    """OpenPose camera parameters: one ``<serial>.xml`` (OpenCV FileStorage) per camera, or a folder of them.

    ``CameraMatrix`` is the 3x4 [R|t] from the first camera's frame (the world here) to this camera's,
    ``Intrinsics`` 3x3, ``Distortion`` 1xN. Translations in millimetres unless ``units`` says otherwise.
    """
    path = Path(path)
    files = sorted(path.glob("*.xml")) if path.is_dir() else [path]
    if not files:
        raise CalibrationError(f"{path}: the folder holds no OpenPose camera *.xml files")
    scale, unit = _scale(units, "mm", str(path))
    cameras = [_read_xml_camera(f, scale) for f in files]
    how = "given" if units else "OpenPose's default, the files state none"
    notes = [
        f"OpenPose XML calibration, {len(cameras)} cameras ({', '.join(c.name for c in cameras)}); "
        f"translations in {unit} ({how}); world frame = the first camera's"
    ]
    return _rig(cameras, str(path), notes, unit)


def read_toml_calibration(path: str | Path, *, units: str | None = None) -> Rig:
    """Pose2Sim / anipose TOML: one table per camera (``size``, ``matrix``, ``distortions``,
    ``rotation`` as a Rodrigues vector, ``translation`` in metres, ``fisheye``); other tables ignored."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise CalibrationError(f"{path}: not a readable TOML file ({exc})") from None
    scale, unit = _scale(units, "m", str(path))
    cameras = []
    for key, table in doc.items():
        if not isinstance(table, dict) or "matrix" not in table:
            continue  # e.g. [metadata]
        missing = [f for f in ("matrix", "rotation", "translation") if f not in table]
        if missing:
            raise CalibrationError(f"{path}: [{key}] lacks field(s) {', '.join(missing)}")
        name = str(table.get("name", key))
        fisheye = table.get("fisheye", False)
        if not isinstance(fisheye, bool):
            raise CalibrationError(f"{path}: [{key}].fisheye must be true or false, got {fisheye!r}")
        cameras.append(
            _camera(
                name,
                table["matrix"],
                table.get("distortions"),
                table["rotation"],
                table["translation"],
                scale,
                f"{path} [{key}]",
                table.get("size"),
                fisheye,
            )
        )
    notes = [
        f"TOML calibration, {len(cameras)} cameras ({', '.join(c.name for c in cameras)}); "
        f"world-to-camera Rodrigues rotations, translations in {unit}"
    ]
    return _rig(cameras, str(path), notes, unit)


def read_json_calibration(path: str | Path, *, units: str | None = None) -> Rig:
    """Plain JSON: ``{"units": "m", "convention": "world_to_camera", "cameras": [{"name", "K", "dist",
    "R" (3x3 or Rodrigues), "t", "size", "fisheye"}, ...]}``; ``cameras`` may also map names to cameras,
    and ``convention`` may be ``camera_to_world`` (R, t are then the camera's pose, inverted here)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        raise CalibrationError(f"{path}: not a readable JSON file ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("cameras"), (list, dict)):
        raise CalibrationError(f"{path}: field 'cameras' (a list or an object of cameras) is missing")
    file_units = doc.get("units")
    if file_units is not None and not isinstance(file_units, str):
        raise CalibrationError(f"{path}: field 'units' must be a string such as 'm' or 'mm'")
    scale, unit = _scale(units or file_units, "m", str(path))
    convention = doc.get("convention", "world_to_camera")
    if convention not in ("world_to_camera", "camera_to_world"):
        raise CalibrationError(
            f"{path}: field 'convention' is {convention!r}; expected 'world_to_camera' or 'camera_to_world'"
        )
    entries = doc["cameras"]
    items = (
        list(entries.items())
        if isinstance(entries, dict)
        else [(c.get("name", str(i)) if isinstance(c, dict) else str(i), c) for i, c in enumerate(entries)]
    )
    cameras = []
    for i, (name, cam) in enumerate(items):
        where = f"{path} cameras[{i}]"
        if not isinstance(cam, dict):
            raise CalibrationError(f"{where}: not a JSON object")
        missing = [f for f in ("K", "R", "t") if f not in cam]
        if missing:
            raise CalibrationError(f"{where}: lacks field(s) {', '.join(missing)}")
        if not isinstance(cam.get("fisheye", False), bool):
            raise CalibrationError(f"{where}: fisheye must be true or false, got {cam['fisheye']!r}")
        camera = _camera(
            str(name),
            cam["K"],
            cam.get("dist"),
            cam["R"],
            cam["t"],
            scale,
            where,
            cam.get("size"),
            cam.get("fisheye", False),
        )
        if convention == "camera_to_world":
            rot = camera.R.T
            camera = Camera(
                camera.name, camera.K, camera.dist, rot, -rot @ camera.t, camera.size, camera.fisheye
            )
        cameras.append(camera)
    how = "given" if units else ("the file's 'units'" if file_units else "default, the file states none")
    notes = [
        f"JSON calibration, {len(cameras)} cameras ({', '.join(c.name for c in cameras)}); {convention} "
        f"extrinsics, translations in {unit} ({how})"
    ]
    return _rig(cameras, str(path), notes, unit)


QUALISYS_SUBPIXELS = 64
"""Qualisys writes focal lengths and principal points in 1/64 pixel."""
_QUALISYS_FLIP = np.diag([1.0, -1.0, -1.0])
"""Qualisys' camera frame (x right, y up, looking along -z) to OpenCV's (x right, y down, along +z)."""


def _qualisys_attributes(
    node: ET.Element | None, keys: Sequence[str], where: str, optional: Mapping[str, float] | None = None
) -> dict[str, float]:
    """The numeric attributes ``keys`` of ``node``; those in ``optional`` take its value when absent or empty."""
    if node is None:
        raise CalibrationError(f"{where}: element missing")
    optional = optional or {}
    values = {}
    for key in (*keys, *optional):
        raw = node.get(key)
        if key in optional and raw in (None, ""):
            values[key] = optional[key]
            continue
        try:
            values[key] = float(raw)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise CalibrationError(f"{where}: attribute {key!r} is {raw!r}, not a number") from None
    return values


def _read_qualisys_camera(node: ET.Element, index: int, scale: float, binning: int, source: str) -> Camera:
    name = node.get("serial") or f"camera{index + 1}"
    where = f"{source} camera {name!r}"
    fov = _qualisys_attributes(
        node.find("fov_video"), ("left", "top", "right", "bottom"), f"{where} <fov_video>"
    )
    pose = _qualisys_attributes(
        node.find("transform"),
        ("x", "y", "z", *(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))),
        f"{where} <transform>",
    )
    distortion = ("radialDistortion1", "radialDistortion2", "tangentalDistortion1", "tangentalDistortion2")
    lens = _qualisys_attributes(
        node.find("intrinsic"),
        ("focalLengthU", "focalLengthV", "centerPointU", "centerPointV", *distortion),
        f"{where} <intrinsic>",
        optional={"radialDistortion3": 0.0},
    )
    coefficients = [lens[key] for key in (*distortion, "radialDistortion3")]
    px = QUALISYS_SUBPIXELS * binning
    K = [
        [lens["focalLengthU"] / px, 0.0, lens["centerPointU"] / px - fov["left"] / binning],
        [0.0, lens["focalLengthV"] / px, lens["centerPointV"] / px - fov["top"] / binning],
        [0.0, 0.0, 1.0],
    ]
    world_to_qualisys = _rotation(
        [[pose[f"r{i}{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)], where, "<transform> rotation"
    )
    rotation = _QUALISYS_FLIP @ world_to_qualisys
    centre = _matrix([pose["x"], pose["y"], pose["z"]], (3,), where, "<transform> position")
    size = ((fov["right"] - fov["left"] + 1) / binning, (fov["bottom"] - fov["top"] + 1) / binning)
    # t in file units: -R @ centre; _camera scales it to metres
    return _camera(name, K, coefficients, rotation, -rotation @ centre, scale, where, size)


def read_qualisys_calibration(path: str | Path, *, units: str | None = None, binning: int = 1) -> Rig:
    """Qualisys Track Manager's calibration export (``.qca.txt``, XML): the active video cameras.

    Each ``<camera>`` gives its position (``<transform>`` x, y, z, millimetres) and the rotation
    r11..r33 (read row by row) from the world to its own frame, which looks along -z with y up; the
    focal lengths and principal point are in 1/64 pixel, the principal point counted from the
    sensor's corner (``<fov_video>`` left, top is the image's); the radial and tangential
    coefficients are taken as OpenCV's k1, k2, p1, p2, k3. ``binning`` is 2 for video recorded
    binned (540p on a 1080p sensor). Marker-only cameras are left out when video cameras are present.
    """
    path = Path(path)
    if binning not in (1, 2, 4):
        raise CalibrationError(f"{path}: binning must be 1, 2 or 4, got {binning}")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise CalibrationError(f"{path}: not a readable Qualisys .qca.txt XML file ({exc})") from None
    if root.tag != "calibration" or root.find("cameras") is None:
        raise CalibrationError(f"{path}: not a Qualisys calibration (no <calibration><cameras>)")
    scale, unit = _scale(units, "mm", str(path))
    nodes = list(root.iter("camera"))
    active = [n for n in nodes if n.get("active", "1") != "0"]
    video = [n for n in active if "video" in (n.get("model") or "").lower()]
    chosen = video or active
    cameras = [_read_qualisys_camera(n, i, scale, binning, str(path)) for i, n in enumerate(chosen)]
    notes = [
        f"Qualisys calibration ({', '.join(c.name for c in cameras)}), {len(cameras)} cameras; positions in "
        f"{unit} ({'given' if units else 'Qualisys writes millimetres'}); world frame = the capture volume's"
    ]
    skipped = len(nodes) - len(chosen)
    if skipped:
        notes.append(f"{skipped} inactive or marker-only camera(s) left out")
    rotated = [n.get("serial") for n in chosen if n.get("viewrotation", "0") not in ("0", "")]
    if rotated:
        notes.append(
            f"camera(s) {', '.join(map(str, rotated))} have a view rotation in QTM; the calibration is used as "
            "the sensor sees, so keypoints must come from unrotated video"
        )
    return _rig(cameras, str(path), notes, unit)


def read_calibration(path: str | Path, *, units: str | None = None) -> Rig:
    """Any supported calibration by its extension: ``.xml`` or a folder of them (OpenPose), ``.toml``,
    ``.json``, ``.qca.txt`` (Qualisys)."""
    path = Path(path)
    if not path.exists():
        raise CalibrationError(f"{path}: no such calibration file or folder")
    if path.name.lower().endswith((".qca.txt", ".qca")):
        return read_qualisys_calibration(path, units=units)
    if path.is_dir() or path.suffix.lower() == ".xml":
        return read_openpose_calibration(path, units=units)
    if path.suffix.lower() == ".toml":
        return read_toml_calibration(path, units=units)
    if path.suffix.lower() == ".json":
        return read_json_calibration(path, units=units)
    raise CalibrationError(
        f"{path}: unknown calibration extension {path.suffix or '(none)'!r}; expected .toml (Pose2Sim, anipose), "
        ".json (K, dist, R, t), .qca.txt (Qualisys) or OpenPose .xml files (a folder of them)"
    )


# --- matching cameras to view folders ----------------------------------------------------------


def _key(name: str) -> str:
    """Lower-case letters and digits, numbers without leading zeros: ``cam_01`` and ``Cam1`` agree."""
    key = "".join(ch for ch in name.lower() if ch.isalnum())
    return re.sub(r"\d+", lambda m: str(int(m.group())), key)


def match_cameras(rig: Rig, views: Sequence[str]) -> tuple[list[Camera], str]:
    """The camera of each view (a folder name): by name where every view names one camera
    (equal or one containing the other, ignoring case, punctuation and leading zeros), else in the order
    given."""
    if len(views) > len(rig.cameras):
        raise CalibrationError(
            f"{rig.source}: {len(views)} camera folders but the calibration has {len(rig.cameras)} cameras "
            f"({', '.join(rig.names)})"
        )
    by_name: list[Camera] = []
    for view in views:
        v = _key(view)
        hits = [c for c in rig.cameras if _key(c.name) and (_key(c.name) == v)]
        if not hits:
            hits = [c for c in rig.cameras if _key(c.name) and (_key(c.name) in v or v in _key(c.name))]
        if len(hits) != 1:
            break
        by_name.append(hits[0])
    if len(by_name) == len(views) and len({c.name for c in by_name}) == len(views):
        how = "by name"
        chosen = by_name
    else:
        how = "in the order given (the folder names do not each name one camera)"
        chosen = list(rig.cameras[: len(views)])
    pairs = ", ".join(f"{v} -> {c.name}" for v, c in zip(views, chosen, strict=True))
    return chosen, f"cameras matched {how}: {pairs}"


def check_image_size(camera: Camera, points: np.ndarray, source: str, margin: float = 0.05) -> str | None:
    """Refuse 2D keypoints (..., 3: x, y, confidence) that reach beyond the calibrated image size.

    Returns a note when they fill under half of it (a calibration at a higher resolution?), else None.
    """
    if camera.size is None:
        return None
    seen = points[..., 2] > 0
    if not seen.any():
        return None
    xy = points[seen][:, :2]
    w, h = camera.size
    hi = xy.max(axis=0)
    lo = xy.min(axis=0)
    if hi[0] > w * (1 + margin) or hi[1] > h * (1 + margin) or (lo < -margin * np.array([w, h])).any():
        raise CalibrationError(
            f"{source}: keypoints reach x {lo[0]:.0f}..{hi[0]:.0f}, y {lo[1]:.0f}..{hi[1]:.0f} px, outside the "
            f"calibrated image size {w}x{h} (field size) of camera {camera.name!r}; is the calibration for another "
            "resolution or camera?"
        )
    if hi[0] < w / 2 and hi[1] < h / 2:
        return (
            f"camera {camera.name!r}: keypoints stay within {hi[0]:.0f}x{hi[1]:.0f} px of a {w}x{h} image; "
            "a calibration at a higher resolution?"
        )
    return None


def describe_rig(rig: Rig) -> list[dict[str, Any]]:
    """JSON-ready camera summaries (name, centre in m, focal length, image size, fisheye)."""
    return [
        {
            "name": c.name,
            "centre_m": [round(float(v), 4) for v in c.centre],
            "focal_px": round(c.focal, 2),
            "size": list(c.size) if c.size else None,
            "fisheye": c.fisheye,
            "distortion": [float(v) for v in c.dist],
        }
        for c in rig.cameras
    ]


def cameras_by_name(rig: Rig) -> Mapping[str, Camera]:
    """Camera name -> camera."""
    return {c.name: c for c in rig.cameras}
