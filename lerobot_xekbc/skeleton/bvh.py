"""BVH motion capture files -> :class:`Body25Sequence` by forward kinematics.

Each joint's local transform is translate(OFFSET + position channels) followed by its rotation
channels composed in the order listed (R = R_first · R_second · R_third, degrees). Joint names are
mapped to BODY25 by the MotionBuilder or the 3ds Max naming scheme of the CMU conversions, or by a
user ``name_map``.

Every motion row must hold exactly as many numbers as the HIERARCHY declares channels, and there
must be as many rows as ``Frames:`` says; OFFSETs and channel values must be finite.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.skeleton.body25 import (
    BODY25_NAMES,
    Body25Sequence,
    build_sequence,
    derive_midpoint,
    index,
    lacking_source_keypoints,
    missing_points,
)

CHANNEL_NAMES: tuple[str, ...] = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Xrotation",
    "Yrotation",
    "Zrotation",
)
_CHANNEL_LOOKUP = {c.lower(): c for c in CHANNEL_NAMES}

MOTIONBUILDER_SCHEME: Mapping[str, str] = {
    "MidHip": "Hips",
    "Neck": "Neck",
    "RShoulder": "RightArm",
    "RElbow": "RightForeArm",
    "RWrist": "RightHand",
    "LShoulder": "LeftArm",
    "LElbow": "LeftForeArm",
    "LWrist": "LeftHand",
    "RHip": "RightUpLeg",
    "RKnee": "RightLeg",
    "RAnkle": "RightFoot",
    "RBigToe": "RightToeBase",
    "LHip": "LeftUpLeg",
    "LKnee": "LeftLeg",
    "LAnkle": "LeftFoot",
    "LBigToe": "LeftToeBase",
}
"""BODY25 -> BVH joint, MotionBuilder style: RightShoulder is the clavicle, RightArm the shoulder joint."""

MAX_SCHEME: Mapping[str, str] = {
    "MidHip": "Hips",
    "Neck": "Neck",
    "RShoulder": "RightShoulder",
    "RElbow": "RightElbow",
    "RWrist": "RightWrist",
    "LShoulder": "LeftShoulder",
    "LElbow": "LeftElbow",
    "LWrist": "LeftWrist",
    "RHip": "RightHip",
    "RKnee": "RightKnee",
    "RAnkle": "RightAnkle",
    "RBigToe": "RightToe",
    "LHip": "LeftHip",
    "LKnee": "LeftKnee",
    "LAnkle": "LeftAnkle",
    "LBigToe": "LeftToe",
}
"""BODY25 -> BVH joint, 3ds Max style: RightCollar is the clavicle, RightShoulder the shoulder joint."""

_SCHEMES = {"MotionBuilder": MOTIONBUILDER_SCHEME, "3ds Max": MAX_SCHEME}
_SIGNATURES = {
    "MotionBuilder": ("RightArm", "RightForeArm", "RightHand", "LeftArm"),
    "3ds Max": ("RightShoulder", "RightElbow", "RightWrist", "LeftShoulder"),
}


@dataclass(frozen=True)
class BvhJoint:
    """One BVH joint: parent index (-1 for a root), OFFSET and channel names in file order."""

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]


@dataclass(frozen=True)
class BvhMotion:
    """A parsed BVH file: joints in file order (parents first), frame time and (T, channels) values."""

    joints: tuple[BvhJoint, ...]
    frame_time: float
    values: np.ndarray

    @property
    def joint_names(self) -> list[str]:
        """Joint names in file order."""
        return [j.name for j in self.joints]


def _numbers(tokens: list[str], count: int, source: str, line: int, what: str) -> np.ndarray:
    if len(tokens) != count:
        raise DemoFormatError(f"{source}: line {line}: {what} needs {count} numbers, got {len(tokens)}")
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise DemoFormatError(f"{source}: line {line}: {what} values {tokens} are not numbers") from None
    if not np.isfinite(values).all():
        raise DemoFormatError(f"{source}: line {line}: {what} values {tokens} must be finite")
    return values


def parse_bvh(text: str, source: str = "<bvh>") -> BvhMotion:
    """Parse BVH text (HIERARCHY with ROOT/JOINT/End Site, then MOTION); ``source`` names it in errors."""
    lines = re.split(r"\r\n|\r|\n", text)
    n = 0
    while n < len(lines) and not lines[n].strip():
        n += 1
    if n >= len(lines) or lines[n].strip().upper() != "HIERARCHY":
        raise DemoFormatError(f"{source}: not a BVH file (the first line must be HIERARCHY)")
    joints: list[dict] = []
    stack: list[int | None] = []  # joint index, or None for an End Site block
    pending: int | None | str = "none"
    hierarchy_start = n + 1
    for n in range(hierarchy_start, len(lines)):
        line = lines[n].strip()
        if not line:
            continue
        keyword, _, rest = line.replace("\t", " ").partition(" ")
        keyword = keyword.upper()
        lineno = n + 1
        if keyword == "MOTION":
            break
        if keyword in ("ROOT", "JOINT"):
            name = rest.strip().removesuffix("{").strip()
            if not name:
                raise DemoFormatError(f"{source}: line {lineno}: {keyword} without a name")
            if keyword == "JOINT" and not stack:
                raise DemoFormatError(f"{source}: line {lineno}: JOINT {name} outside any ROOT")
            if stack and stack[-1] is None:
                raise DemoFormatError(f"{source}: line {lineno}: JOINT {name} inside an End Site")
            parent = stack[-1] if stack else -1
            joints.append({"name": name, "parent": parent, "offset": None, "channels": (), "line": lineno})
            pending = len(joints) - 1
            if line.endswith("{"):
                stack.append(pending)
                pending = "none"
        elif keyword == "END":
            pending = None
            if line.endswith("{"):
                stack.append(None)
                pending = "none"
        elif line == "{":
            if pending == "none":
                raise DemoFormatError(
                    f"{source}: line {lineno}: '{{' without a ROOT, JOINT or End Site before it"
                )
            stack.append(pending)  # type: ignore[arg-type]
            pending = "none"
        elif line == "}":
            if not stack:
                raise DemoFormatError(f"{source}: line {lineno}: unbalanced '}}'")
            stack.pop()
        elif keyword == "OFFSET":
            offset = _numbers(rest.split(), 3, source, lineno, "OFFSET")
            if not stack:
                raise DemoFormatError(f"{source}: line {lineno}: OFFSET outside a joint")
            if stack[-1] is not None:
                joints[stack[-1]]["offset"] = offset
        elif keyword == "CHANNELS":
            parts = rest.split()
            if (
                not parts
                or not (parts[0].isascii() and parts[0].isdigit())
                or len(parts) != int(parts[0]) + 1
            ):
                raise DemoFormatError(
                    f"{source}: line {lineno}: CHANNELS must be a count followed by that many names"
                )
            if not stack or stack[-1] is None:
                raise DemoFormatError(f"{source}: line {lineno}: CHANNELS outside a joint")
            unknown = [p for p in parts[1:] if p.lower() not in _CHANNEL_LOOKUP]
            if unknown:
                raise DemoFormatError(
                    f"{source}: line {lineno}: unknown channel {unknown[0]!r} for joint {joints[stack[-1]]['name']}; "
                    f"expected {', '.join(CHANNEL_NAMES)}"
                )
            joints[stack[-1]]["channels"] = tuple(_CHANNEL_LOOKUP[p.lower()] for p in parts[1:])
        else:
            raise DemoFormatError(f"{source}: line {lineno}: unexpected {line[:40]!r} in HIERARCHY")
    else:
        raise DemoFormatError(f"{source}: no MOTION section")
    if stack:
        raise DemoFormatError(f"{source}: HIERARCHY ends with {len(stack)} unclosed '{{'")
    if not joints:
        raise DemoFormatError(f"{source}: HIERARCHY defines no joints")
    for j in joints:
        if j["offset"] is None:
            raise DemoFormatError(f"{source}: line {j['line']}: joint {j['name']} has no OFFSET")
    return _parse_motion(lines, n + 1, joints, source)


def _parse_motion(lines: list[str], start: int, joints: list[dict], source: str) -> BvhMotion:
    body = [(i + 1, ln) for i, ln in enumerate(lines[start:], start=start) if ln.strip()]
    frames_match = (
        re.match(r"frames:\s*([0-9]{1,15})\s*$", body[0][1].strip(), re.IGNORECASE) if body else None
    )
    time_match = (
        re.match(r"frame\s+time:\s*(\S+)\s*$", body[1][1].strip(), re.IGNORECASE) if len(body) > 1 else None
    )
    if not frames_match or not time_match:
        raise DemoFormatError(
            f"{source}: MOTION must be followed by 'Frames: <n>' and 'Frame Time: <seconds>' lines"
        )
    frames = int(frames_match.group(1))
    if frames == 0:
        raise DemoFormatError(f"{source}: line {body[0][0]}: 'Frames: 0', the file holds no motion")
    try:
        frame_time = float(time_match.group(1))
    except ValueError:
        raise DemoFormatError(
            f"{source}: line {body[1][0]}: Frame Time {time_match.group(1)!r} is not a number"
        ) from None
    rows = body[2:]
    width = sum(len(j["channels"]) for j in joints)
    if len(rows) != frames:
        raise DemoFormatError(f"{source}: 'Frames: {frames}' but {len(rows)} motion rows follow")
    for k, (lineno, ln) in enumerate(rows):
        count = len(ln.split())
        if count != width:
            raise DemoFormatError(
                f"{source}: line {lineno} (frame {k}): {count} values, the HIERARCHY has {width} channels"
            )
    try:
        values = np.array(" ".join(ln for _, ln in rows).split(), dtype=np.float64)
    except ValueError:
        for k, (lineno, ln) in enumerate(rows):
            for p in ln.split():
                try:
                    float(p)
                except ValueError:
                    raise DemoFormatError(
                        f"{source}: line {lineno} (frame {k}): {p!r} is not a number"
                    ) from None
        raise DemoFormatError(f"{source}: the motion rows do not hold {frames} x {width} numbers") from None
    values = values.reshape(frames, width)
    bad = ~np.isfinite(values)
    if bad.any():
        k, c = (int(i) for i in np.argwhere(bad)[0])
        owners = [(j["name"], ch) for j in joints for ch in j["channels"]]
        raise DemoFormatError(
            f"{source}: line {rows[k][0]} (frame {k}): joint {owners[c][0]} channel {owners[c][1]} is {values[k, c]}"
        )
    parsed = tuple(BvhJoint(j["name"], j["parent"], j["offset"], j["channels"]) for j in joints)
    return BvhMotion(joints=parsed, frame_time=frame_time, values=values)


def _axis_rotation(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about a principal axis."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    rot = np.zeros((len(a), 3, 3))
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - i - j
    rot[:, k, k] = 1.0
    rot[:, i, i], rot[:, i, j], rot[:, j, i], rot[:, j, j] = c, -s, s, c
    return rot


def forward_kinematics(motion: BvhMotion) -> np.ndarray:
    """(T, J, 3) global joint positions in file units and axes."""
    frames = motion.values.shape[0]
    positions = np.zeros((frames, len(motion.joints), 3))
    rotations = np.zeros((frames, len(motion.joints), 3, 3))
    column = 0
    for j, joint in enumerate(motion.joints):
        translation = np.broadcast_to(joint.offset, (frames, 3)).copy()
        local = np.broadcast_to(np.eye(3), (frames, 3, 3))
        for channel in joint.channels:
            value = motion.values[:, column]
            column += 1
            if channel.endswith("position"):
                translation[:, "XYZ".index(channel[0])] += value
            else:
                local = local @ _axis_rotation(channel[0], value)
        if joint.parent < 0:
            positions[:, j], rotations[:, j] = translation, local
        else:
            parent_rot = rotations[:, joint.parent]
            positions[:, j] = positions[:, joint.parent] + np.einsum("tij,tj->ti", parent_rot, translation)
            rotations[:, j] = parent_rot @ local
    return positions


def _bare(name: str) -> str:
    """Joint name without a namespace prefix ('mixamorig:RightArm' -> 'rightarm'), lower case."""
    return name.rsplit(":", 1)[-1].strip().lower()


def detect_naming_scheme(joint_names: list[str], source: str = "<bvh>") -> tuple[str, dict[str, str]]:
    """Which CMU conversion naming scheme the joints follow; returns (scheme, BODY25 -> joint name)."""
    by_bare = {_bare(n): n for n in reversed(joint_names)}
    matches = [s for s, sig in _SIGNATURES.items() if all(n.lower() in by_bare for n in sig)]
    if len(matches) != 1:
        why = "both" if matches else "neither"
        raise DemoFormatError(
            f"{source}: the BVH joint names match {why} of the MotionBuilder (RightArm, RightForeArm, RightHand) "
            f"and 3ds Max (RightShoulder, RightElbow, RightWrist) schemes; pass name_map={{BODY25 name: joint name}}. "
            f"Joints in the file: {', '.join(joint_names)}"
        )
    scheme = matches[0]
    mapping = {
        body: by_bare[joint.lower()] for body, joint in _SCHEMES[scheme].items() if joint.lower() in by_bare
    }
    return scheme, mapping


def _user_mapping(name_map: Mapping[str, str], joint_names: list[str], source: str) -> dict[str, str]:
    by_bare = {_bare(n): n for n in reversed(joint_names)}
    mapping = {}
    for body, joint in name_map.items():
        body = BODY25_NAMES[index(body)]
        if joint in joint_names:
            mapping[body] = joint
        elif _bare(joint) in by_bare:
            mapping[body] = by_bare[_bare(joint)]
        else:
            raise DemoFormatError(
                f"{source}: name_map maps {body} to {joint!r}, which is not a joint of the file; joints: {', '.join(joint_names)}"
            )
    return mapping


def read_bvh(
    path: str | Path,
    *,
    units: str = "auto",
    scale: float = 1.0,
    up: str = "y",
    fps: float | None = None,
    name_map: Mapping[str, str] | None = None,
) -> Body25Sequence:
    """Read a BVH file into BODY25 keypoints by forward kinematics.

    ``units``: the file's length unit ('auto', the default: BVH states none, so it is decided from
    the skeleton's segment lengths against human ranges; or 'cm', 'm', 'mm', 'inch'), then
    multiplied by ``scale``. ``up``: the file's up axis ('y', the BVH convention). ``fps``
    overrides 1 / Frame Time. ``name_map`` (BODY25 name -> joint name) replaces scheme detection.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DemoFormatError(f"{path}: cannot read the BVH file ({exc})") from None
    motion = parse_bvh(text, str(path))
    names = motion.joint_names
    notes = []
    if name_map is None:
        scheme, mapping = detect_naming_scheme(names, str(path))
        clavicle = {"MotionBuilder": "RightShoulder", "3ds Max": "RightCollar"}[scheme]
        notes.append(
            f"joint names follow the {scheme} scheme ({clavicle} is the clavicle, RShoulder = {mapping['RShoulder']})"
        )
    else:
        mapping = _user_mapping(name_map, names, str(path))
        notes.append("joint names mapped by the name_map option")
    have = set(mapping)
    lacking = lacking_source_keypoints(have)
    if lacking:
        raise DemoFormatError(
            f"{path}: no BVH joint for {', '.join(lacking)}, needed for the right arm and the torso frame; "
            f"joints in the file: {', '.join(names)}"
        )
    with np.errstate(over="ignore", invalid="ignore"):
        positions = forward_kinematics(motion)
    kp = missing_points(len(positions))
    for body, joint in mapping.items():
        kp[:, index(body), :3] = positions[:, names.index(joint)]
        kp[:, index(body), 3] = 1.0
    if "MidHip" not in have:
        notes.append(derive_midpoint(kp, "MidHip", "RHip", "LHip"))
    if "Neck" not in have:
        notes.append(derive_midpoint(kp, "Neck", "RShoulder", "LShoulder"))
    unmapped = [n for n in BODY25_NAMES if n not in have | {"MidHip", "Neck"}]
    if unmapped:
        notes.append(f"BODY25 keypoints without a BVH joint are missing: {', '.join(unmapped)}")
    if fps is None:
        if not motion.frame_time > 0:
            raise DemoFormatError(f"{path}: Frame Time {motion.frame_time} is not positive; pass fps=")
        fps = 1.0 / motion.frame_time
        notes.append(f"fps {fps:g} from Frame Time {motion.frame_time:g} s")
    if units != "auto":
        notes.append(f"units {units} (option), scale {float(scale):g}")
    options = {
        "units": units,
        "scale": scale,
        "up": up,
        "fps": fps,
        "name_map": dict(name_map) if name_map else None,
    }
    return build_sequence(
        kp,
        fps=fps,
        units=units,
        up=up,
        fmt="bvh",
        files=[str(path)],
        options=options,
        notes=notes,
        scale=scale,
        units_from="the units option",
    )
