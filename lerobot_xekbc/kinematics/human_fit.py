"""Fit the human arm model to BODY25 keypoints: joint angles q_h(t), end-effector pose x_h(t), d_h.

The arm model's joint chain (``human_arm.py``) is solved in closed form from the segment directions
in the torso frame: the upper-arm direction gives shoulder pitch and yaw (shoulder roll held at its
rest value, see the model), the forearm direction in the upper-arm frame gives humeral rotation and
elbow flexion, and with hand keypoints the hand direction in the forearm frame gives the wrist.
Directions, not positions, are matched, so segment-length jitter does not leak into the angles.
Where an angle is undetermined (straight elbow, arm along the shoulder's yaw axis) it keeps its
previous value. Angles are projected into the model's joint limits; projected frames are counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.kinematics.human_arm import HUMAN_JOINT_LIMITS, HumanArmSpec, human_arm_model
from lerobot_xekbc.skeleton.body25 import Body25Sequence, Keypoint, hand_index, torso_frames, points_in_torso_frame

# Below these sines an angle is undetermined and holds its previous value.
STRAIGHT_ELBOW_SIN = np.sin(np.radians(2.0))
ALIGNED_UPPER_ARM_COS = np.cos(np.radians(88.0))
HAND_DIRECTION_KEYPOINT = "MiddleMCP"


@dataclass(frozen=True)
class HumanArmMotion:
    """The demonstrator's arm over time, in the torso frame (origin at the right shoulder)."""

    q: np.ndarray  # (T, dof) joint angles in HumanArmSpec(dof).joint_names order
    spec: HumanArmSpec  # segment lengths: medians over the demo
    fps: float
    ee_position: np.ndarray  # (T, 3) model FK of the tip (wrist for 5 DoF, hand for 7 DoF)
    ee_rotation: np.ndarray  # (T, 3, 3)
    shoulder: np.ndarray  # (T, 3) keypoints in the torso frame (the shoulder is the origin)
    elbow: np.ndarray
    wrist: np.ndarray
    upper_arm_lengths: np.ndarray  # (T,) per-frame keypoint distances
    forearm_lengths: np.ndarray
    elbow_flexion: np.ndarray  # (T,) rad, from the keypoints: 0 = straight arm
    clamped_frames: np.ndarray  # (T,) bool: a fitted angle was projected into the limits
    held_frames: np.ndarray  # (T,) bool: an undetermined angle kept its previous value
    notes: tuple[str, ...] = field(default=())

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.spec.joint_names

    @property
    def num_frames(self) -> int:
        return int(self.q.shape[0])

    @property
    def scale_constant(self) -> float:
        """d_h of eq. (1) for this demonstrator (upper arm + forearm [+ hand])."""
        return human_arm_model(self.spec).scale_constant

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) / self.fps


def _rot_x(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = 1
    out[..., 1, 1], out[..., 1, 2], out[..., 2, 1], out[..., 2, 2] = c, -s, s, c
    return out


def _rot_y(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 1, 1] = 1
    out[..., 0, 0], out[..., 0, 2], out[..., 2, 0], out[..., 2, 2] = c, s, -s, c
    return out


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 2, 2] = 1
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _wrap_near(angle: np.ndarray, reference: float) -> np.ndarray:
    return reference + (angle - reference + np.pi) % (2 * np.pi) - np.pi


def _pitch_yaw(direction: np.ndarray, limits: tuple[tuple[float, float], tuple[float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pitch, yaw, undetermined) with Ry(pitch) Rz(yaw) e_x = direction, in joint limits if possible."""
    yaw = np.arcsin(np.clip(direction[:, 1], -1.0, 1.0))
    pitch = np.arctan2(-direction[:, 2], direction[:, 0])
    # The other branch (pitch + pi, -pi - yaw) reaches yaw beyond +-90 deg.
    alt_yaw = np.where(yaw >= 0, np.pi - yaw, -np.pi - yaw)
    alt_pitch = _wrap_near(pitch + np.pi, np.mean(limits[0]))
    pitch = _wrap_near(pitch, np.mean(limits[0]))

    def inside(p: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (limits[0][0] <= p) & (p <= limits[0][1]) & (limits[1][0] <= y) & (y <= limits[1][1])

    use_alt = ~inside(pitch, yaw) & inside(alt_pitch, alt_yaw)
    undetermined = np.abs(np.cos(yaw)) < ALIGNED_UPPER_ARM_COS
    return np.where(use_alt, alt_pitch, pitch), np.where(use_alt, alt_yaw, yaw), undetermined


def _hold(values: np.ndarray, undetermined: np.ndarray, rest: float) -> np.ndarray:
    """Replace undetermined entries by the last determined value (``rest`` before the first)."""
    out = values.copy()
    last = rest
    for t in range(out.shape[0]):
        if undetermined[t] or not np.isfinite(out[t]):
            out[t] = last
        else:
            last = out[t]
    return out


def _median_length(lengths: np.ndarray, name: str, seq: Body25Sequence) -> float:
    finite = lengths[np.isfinite(lengths)]
    if finite.size == 0:
        raise DemoFormatError(f"{_where(seq)}: no frame has the keypoints to measure the {name}")
    return float(np.median(finite))


def _where(seq: Body25Sequence) -> str:
    return ", ".join(seq.source.files[:1]) or seq.source.format


def fit_human_arm(seq: Body25Sequence, dof: int | None = None, rest_elbow_roll: float = 0.8) -> HumanArmMotion:
    """Joint angles of the demonstrator's right arm in every frame of ``seq``.

    ``dof``: 5 (body keypoints) or 7 (needs right-hand keypoints); None picks 7 when the sequence
    carries hand keypoints for every frame, else 5. Frames must have the torso and right-arm
    keypoints (fill gaps first); a frame without them is an error that names it.
    """
    frames = torso_frames(seq)
    body = points_in_torso_frame(frames, seq.keypoints[:, :, :3])
    shoulder, elbow, wrist = body[:, Keypoint.RShoulder], body[:, Keypoint.RElbow], body[:, Keypoint.RWrist]
    hand = None
    if seq.hand_right is not None:
        hand_points = points_in_torso_frame(frames, seq.hand_right[:, :, :3])
        hand = hand_points[:, hand_index(HAND_DIRECTION_KEYPOINT)]
    if dof is None:
        dof = 7 if hand is not None and np.isfinite(hand).all() else 5
    if dof == 7 and (hand is None or not np.isfinite(hand).all()):
        raise DemoFormatError(f"{_where(seq)}: the 7-DoF arm needs right-hand keypoints ({HAND_DIRECTION_KEYPOINT}) in every frame")
    bad = ~(np.isfinite(shoulder).all(1) & np.isfinite(elbow).all(1) & np.isfinite(wrist).all(1))
    if bad.any():
        listed = ", ".join(str(i) for i in np.flatnonzero(bad)[:20])
        raise DemoFormatError(
            f"{_where(seq)}: frames {listed}{' ...' if bad.sum() > 20 else ''} lack a torso or right-arm keypoint "
            f"(RShoulder, RElbow, RWrist, LShoulder, Neck, MidHip); fill the gaps first"
        )
    upper = elbow - shoulder
    fore = wrist - elbow
    upper_len, fore_len = np.linalg.norm(upper, axis=1), np.linalg.norm(fore, axis=1)
    if (upper_len < 1e-6).any() or (fore_len < 1e-6).any():
        frame = int(np.flatnonzero((upper_len < 1e-6) | (fore_len < 1e-6))[0])
        raise DemoFormatError(f"{_where(seq)}: frame {frame}: elbow coincides with the shoulder or the wrist")
    u, f_world = upper / upper_len[:, None], fore / fore_len[:, None]
    elbow_flexion = np.arccos(np.clip(np.sum(u * f_world, axis=1), -1.0, 1.0))

    lim = HUMAN_JOINT_LIMITS
    pitch, yaw, arm_undetermined = _pitch_yaw(u, (lim["shoulder_pitch"], lim["shoulder_yaw"]))
    pitch = _hold(pitch, arm_undetermined, 1.2)
    yaw = _hold(yaw, arm_undetermined, 0.0)
    r_upper = _rot_y(pitch) @ _rot_z(yaw)
    f = np.einsum("tji,tj->ti", r_upper, f_world)
    flexion = np.arccos(np.clip(f[:, 0], -1.0, 1.0))
    straight = np.sin(flexion) < STRAIGHT_ELBOW_SIN
    humeral = _wrap_near(np.arctan2(f[:, 2], f[:, 1]), np.mean(lim["elbow_roll"]))
    humeral = _hold(humeral, straight, rest_elbow_roll)
    columns = [np.zeros(seq.num_frames), pitch, yaw, humeral, flexion]
    held = arm_undetermined | straight
    notes = [
        "shoulder_roll held at its rest value 0: with shoulder, elbow and wrist keypoints it is not "
        "separable from elbow_roll (humeral rotation)"
    ]
    if dof == 7:
        r_fore = r_upper @ _rot_x(humeral) @ _rot_z(flexion)
        h = _unit(np.einsum("tji,tj->ti", r_fore, hand - wrist))
        w_pitch, w_yaw, wrist_undetermined = _pitch_yaw(h, (lim["wrist_pitch"], lim["wrist_yaw"]))
        columns += [_hold(w_pitch, wrist_undetermined, 0.0), _hold(w_yaw, wrist_undetermined, 0.0)]
        held |= wrist_undetermined
    q = np.column_stack(columns)
    spec = HumanArmSpec(
        upper_arm=_median_length(upper_len, "upper arm", seq),
        forearm=_median_length(fore_len, "forearm", seq),
        hand=_median_length(np.linalg.norm(hand - wrist, axis=1), "hand", seq) if dof == 7 else HumanArmSpec.hand,
        dof=dof,
    )
    model = human_arm_model(spec)
    q_clipped = model.clip(q)
    clamped = np.any(np.abs(q_clipped - q) > 1e-12, axis=1)
    if clamped.any():
        notes.append(f"{int(clamped.sum())} of {seq.num_frames} frames had an angle projected into the joint limits")
    if held.any():
        notes.append(f"{int(held.sum())} frames had an undetermined angle (straight elbow or arm along the yaw axis) held")
    poses = [model.fk(qt) for qt in q_clipped]
    return HumanArmMotion(
        q=q_clipped,
        spec=spec,
        fps=seq.fps,
        ee_position=np.array([p.position for p in poses]),
        ee_rotation=np.array([p.rotation for p in poses]),
        shoulder=shoulder,
        elbow=elbow,
        wrist=wrist,
        upper_arm_lengths=upper_len,
        forearm_lengths=fore_len,
        elbow_flexion=elbow_flexion,
        clamped_frames=clamped,
        held_frames=held,
        notes=tuple(notes),
    )
