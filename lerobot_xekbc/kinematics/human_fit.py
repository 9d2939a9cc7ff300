"""Fit the human arm model to BODY25 keypoints: joint angles q_h(t), end-effector pose x_h(t), d_h.

The arm model's joint chain (``human_arm.py``) is solved in closed form from the segment directions
in the torso frame: the upper-arm direction gives shoulder pitch and yaw (shoulder roll held at its
rest value, see the model), the forearm direction in the upper-arm frame gives humeral rotation and
elbow flexion, and with hand keypoints the hand direction in the forearm frame gives the wrist.
Directions, not positions, are matched, so segment-length jitter does not leak into the angles.

The fit is continuous through the singular postures. Shoulder pitch is undetermined with the upper
arm along the pitch axis (out to the side or across the chest), humeral rotation with a straight
elbow, wrist pitch with the hand along the wrist-pitch axis; near them the closed form swings with
the keypoint noise. There the angle is blended with, or interpolated from, the neighbouring frames
(``angle_continuity``), and the angles after it in the chain are solved for the directions given
it, so the fit stays a fit. Pitch is continued modulo pi: the arm can pass through the pitch axis,
yaw then going beyond 90 degrees, instead of flipping pitch by 180 degrees. Each angle is unwrapped
along time and shifted by whole turns (and pitch by half turns, with yaw and humeral rotation
following) to lie inside the joint limits where it can; what remains outside is projected into
them, and projected frames are counted. :func:`unexplained_jumps` flags any frame whose joint step
is larger than the keypoints' motion explains.

The left arm is fitted as the right arm of the body mirrored across its sagittal plane
(:func:`mirror_body`): left and right keypoints swap places and every point is reflected through
the plane halfway between the shoulders, normal to the shoulder line. In the mirrored body's torso
frame the left arm's keypoints are the real ones relative to the left shoulder with the lateral
axis reversed, so the right-arm model, its joint matrix and everything after it apply unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.kinematics.angle_continuity import (
    best_turn,
    continuous_angle,
    limit_distance,
    wrapped_limit_distance,
)
from lerobot_xekbc.kinematics.human_arm import HUMAN_JOINT_LIMITS, HumanArmSpec, human_arm_model
from lerobot_xekbc.skeleton.body25 import (
    BODY25_NAMES,
    Body25Sequence,
    Keypoint,
    hand_index,
    index,
    points_in_torso_frame,
    torso_frames,
)

ARMS = ("right", "left")
"""The demonstrator's arms the fit takes; the left one through the mirrored body."""

HAND_DIRECTION_KEYPOINT = "MiddleMCP"
# Conditioning bands (sines of the angle to the singular posture): below the first value a frame's
# own value of the angle is noise and the angle is interpolated from its neighbours; from the second
# value on the frame's closed-form value is kept exactly; in between the two are blended.
SHOULDER_BAND = (float(np.sin(np.radians(5.0))), float(np.sin(np.radians(25.0))))  # upper arm to pitch axis
ELBOW_BAND = (float(np.sin(np.radians(3.0))), float(np.sin(np.radians(25.0))))  # elbow flexion
WRIST_BAND = (float(np.sin(np.radians(5.0))), float(np.sin(np.radians(20.0))))  # hand to wrist-pitch axis
# Weight of a squared joint step (rad^2) against a frame's squared direction error: a blended angle
# tracking its frames alone would move at most 1 / (2 sqrt(STEP_WEIGHT)) = 3 times as fast as the
# segment direction it is fitted to, about the rate of an exact fit at the top of the bands.
STEP_WEIGHT = 1.0 / 36.0
# A joint step is explained by the keypoints when it is at most JUMP_GAIN times the elbow and wrist
# displacement over the shortest segment, plus JUMP_FLOOR_RAD (see explained_steps).
JUMP_GAIN = 4.0
JUMP_FLOOR_RAD = 0.05
# The fit's bound on the step of a blended angle, as a share of the explained step.
FIT_STEP_SHARE = 0.75
_CLAMP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class HumanArmMotion:
    """The demonstrator's arm over time, in the torso frame (origin at the right shoulder; for the
    left arm, the mirrored body's torso frame, origin at the left shoulder)."""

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
    held_frames: np.ndarray  # (T,) bool: an angle near its singular posture was blended with its neighbours
    notes: tuple[str, ...] = field(default=())
    hand: np.ndarray | None = None  # (T, 3) hand keypoint (MiddleMCP) in the torso frame, 7-DoF fits
    arm: str = "right"  # the demonstrator's arm; "left" is the right arm of the mirrored body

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


def _in_frame(rotation: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(T, 3) vectors ``v`` expressed in the frames ``rotation`` (T, 3, 3)."""
    return np.einsum("tji,tj->ti", rotation, v)


def _yaw_given_pitch(direction: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Yaw (unwrapped along time) nearest to Ry(pitch) Rz(yaw) e_x = direction, for a given pitch."""
    along = direction[:, 0] * np.cos(pitch) - direction[:, 2] * np.sin(pitch)
    return np.unwrap(np.arctan2(direction[:, 1], along))


def _pitch_candidates(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pitch, conditioning): the closed-form pitch of Ry(pitch) Rz(yaw) e_x = direction (defined up
    to the half turn that takes yaw to pi - yaw) and the distance sine of direction to the y axis."""
    return np.arctan2(-direction[:, 2], direction[:, 0]), np.hypot(direction[:, 0], direction[:, 2])


def _clip(values: np.ndarray, name: str) -> np.ndarray:
    low, high = HUMAN_JOINT_LIMITS[name]
    return np.clip(values, low, high)


def _shoulder_penalty(
    raw_pitch: np.ndarray, direction: np.ndarray, raw_roll: np.ndarray, elbow_conditioning: np.ndarray
) -> Callable[[np.ndarray], np.ndarray]:
    """Per-frame distance outside the limits of a pitch sequence (copies of the closed-form pitch
    by half turns), with the yaw and humeral rotation that go with it; humeral rotation counts in
    proportion to how well the bent elbow determines it."""
    lim = HUMAN_JOINT_LIMITS
    raw_yaw = np.arcsin(np.clip(direction[:, 1], -1.0, 1.0))
    roll_share = np.minimum(elbow_conditioning / ELBOW_BAND[1], 1.0)

    def penalty(pitch: np.ndarray) -> np.ndarray:
        half_turns = np.round((pitch - raw_pitch) / np.pi)
        yaw = np.where(half_turns % 2 == 0, raw_yaw, np.pi - raw_yaw)
        roll = raw_roll + half_turns * np.pi
        return (
            limit_distance(pitch, lim["shoulder_pitch"])
            + wrapped_limit_distance(yaw, lim["shoulder_yaw"])
            + roll_share * wrapped_limit_distance(roll, lim["elbow_roll"])
        )

    return penalty


def _limit_penalty(name: str) -> Callable[[np.ndarray], np.ndarray]:
    return lambda angles: limit_distance(angles, HUMAN_JOINT_LIMITS[name])


def _fit_shoulder(
    upper: np.ndarray, fore: np.ndarray, max_step: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pitch, yaw, conditioning) before the limits: pitch continued modulo pi through the pitch
    axis (half turns chosen with the joint limits), yaw fitted to the upper arm given it."""
    raw_pitch, conditioning = _pitch_candidates(upper)
    primary = _in_frame(_rot_y(raw_pitch) @ _rot_z(np.arcsin(np.clip(upper[:, 1], -1.0, 1.0))), fore)
    primary_roll, elbow_conditioning = (
        np.arctan2(primary[:, 2], primary[:, 1]),
        np.hypot(primary[:, 1], primary[:, 2]),
    )
    penalty = _shoulder_penalty(raw_pitch, upper, primary_roll, elbow_conditioning)
    pitch = continuous_angle(
        raw_pitch, conditioning, SHOULDER_BAND, STEP_WEIGHT, True, 1.2, max_step, penalty
    )
    return pitch, best_turn(_yaw_given_pitch(upper, pitch), HUMAN_JOINT_LIMITS["shoulder_yaw"]), conditioning


def _fit_elbow(
    fore: np.ndarray, max_step: np.ndarray, rest_roll: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(humeral rotation, flexion, conditioning) before the limits, from the forearm direction in the
    upper-arm frame: humeral rotation continued through the straight arm, flexion fitted given it."""
    conditioning = np.hypot(fore[:, 1], fore[:, 2])
    roll = continuous_angle(
        np.arctan2(fore[:, 2], fore[:, 1]),
        conditioning,
        ELBOW_BAND,
        STEP_WEIGHT,
        False,
        rest_roll,
        max_step,
        _limit_penalty("elbow_roll"),
    )
    held_roll = _clip(roll, "elbow_roll")
    in_plane = fore[:, 1] * np.cos(held_roll) + fore[:, 2] * np.sin(held_roll)
    flexion = best_turn(np.unwrap(np.arctan2(in_plane, fore[:, 0])), HUMAN_JOINT_LIMITS["elbow_yaw"])
    return roll, flexion, conditioning


def _fit_wrist(hand: np.ndarray, max_step: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wrist pitch, wrist yaw, conditioning) before the limits, from the hand direction in the
    forearm frame."""
    raw_pitch, conditioning = _pitch_candidates(hand)
    pitch = continuous_angle(
        raw_pitch, conditioning, WRIST_BAND, STEP_WEIGHT, False, 0.0, max_step, _limit_penalty("wrist_pitch")
    )
    yaw = best_turn(_yaw_given_pitch(hand, _clip(pitch, "wrist_pitch")), HUMAN_JOINT_LIMITS["wrist_yaw"])
    return pitch, yaw, conditioning


def _median_length(lengths: np.ndarray, name: str, seq: Body25Sequence) -> float:
    finite = lengths[np.isfinite(lengths)]
    if finite.size == 0:
        raise DemoFormatError(f"{_where(seq)}: no frame has the keypoints to measure the {name}")
    return float(np.median(finite))


def _where(seq: Body25Sequence) -> str:
    return ", ".join(seq.source.files[:1]) or seq.source.format


def _band_note(conditioning: np.ndarray, band: tuple[float, float], what: str, angle: str) -> str | None:
    blended = int((conditioning < band[1]).sum())
    if not blended:
        return None
    undetermined = int((conditioning < band[0]).sum())
    low, high = (float(np.degrees(np.arcsin(b))) for b in band)
    return (
        f"{blended} frames near {what} (within {high:.0f} deg; {undetermined} within {low:.0f} deg, where {angle} is "
        f"undetermined) took a {angle} blended by least squares with their neighbours' (interpolated where "
        f"undetermined), and the later angles fitted to the keypoints given it"
    )


def _side(arm: str) -> str:
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {', '.join(ARMS)}, not {arm!r}")
    return arm[0].upper()


def arm_keypoints(arm: str) -> tuple[str, str, str]:
    """The BODY25 shoulder, elbow and wrist of one of the demonstrator's arms."""
    side = _side(arm)
    return (f"{side}Shoulder", f"{side}Elbow", f"{side}Wrist")


def fit_keypoints(arm: str) -> tuple[str, ...]:
    """The keypoints fitting ``arm`` needs in every frame: the arm's and the torso frame's."""
    other = "left" if arm == "right" else "right"
    return (*arm_keypoints(arm), arm_keypoints(other)[0], "Neck", "MidHip")


def mirrored_name(name: str) -> str:
    """The BODY25 name of a keypoint's mirror image: RShoulder <-> LShoulder; midline points stay."""
    if len(name) > 1 and name[0] in "RL" and name[1].isupper():
        return ("L" if name[0] == "R" else "R") + name[1:]
    return name


_MIRROR = [index(mirrored_name(name)) for name in BODY25_NAMES]


def mirror_body(seq: Body25Sequence) -> Body25Sequence:
    """The body of ``seq`` mirrored across its sagittal plane in every frame.

    The plane passes halfway between the shoulders, normal to the shoulder line; left and right
    keypoints swap, so the mirrored body's right arm is the real left arm's mirror image and the
    shoulders stay where they are. Frames without both shoulders have no plane and become missing.
    The readers carry no left-hand keypoints, so the mirrored body has no hand.
    """
    kp = seq.keypoints
    r_sh, l_sh = kp[:, Keypoint.RShoulder, :3], kp[:, Keypoint.LShoulder, :3]
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = (l_sh - r_sh) / np.linalg.norm(l_sh - r_sh, axis=1, keepdims=True)
        centre = (l_sh + r_sh) / 2.0
        points = kp[:, :, :3]
        depth = np.sum((points - centre[:, None]) * normal[:, None], axis=2)
        reflected = points - 2.0 * depth[..., None] * normal[:, None]
    mirrored = np.concatenate((reflected[:, _MIRROR], kp[:, _MIRROR, 3:4]), axis=2)
    missing = ~np.isfinite(mirrored[..., :3]).all(axis=2)
    mirrored[missing] = [np.nan, np.nan, np.nan, 0.0]
    note = "left arm: the body mirrored across its sagittal plane (the left arm fitted as a right arm)"
    return Body25Sequence(mirrored, seq.fps, None, seq.source.with_notes(note))


def check_arm_present(seq: Body25Sequence, arm: str, where: str | None = None) -> None:
    """Refuse a capture in which one of the arm's keypoints is in no frame, naming the arm and file."""
    absent = [name for name in arm_keypoints(arm) if not (seq.confidence(name) > 0).any()]
    if absent:
        other = "left" if arm == "right" else "right"
        present = all((seq.confidence(name) > 0).any() for name in arm_keypoints(other))
        hint = f"; the {other} arm is there (--arm {other})" if present else ""
        raise DemoFormatError(
            f"{where or _where(seq)}: the {arm} arm is missing from the capture: {', '.join(absent)} "
            f"in none of its {seq.num_frames} frames{hint}"
        )


def fit_human_arm(
    seq: Body25Sequence, dof: int | None = None, rest_elbow_roll: float = 0.8, arm: str = "right"
) -> HumanArmMotion:
    """Joint angles of one of the demonstrator's arms (the right by default) in every frame of ``seq``.

    ``dof``: 5 (body keypoints) or 7 (needs the arm's hand keypoints); None picks 7 when the
    sequence carries hand keypoints for every frame, else 5. Frames must have the torso and arm
    keypoints (fill gaps first); a frame without them is an error that names it.
    ``rest_elbow_roll`` is taken only where no frame determines humeral rotation. ``arm="left"``
    fits the right arm of the mirrored body (:func:`mirror_body`); its angles, positions and
    keypoints are in the mirrored body's torso frame (origin the left shoulder, y toward the right).
    """
    _side(arm)
    if arm == "left":
        check_arm_present(seq, arm)
        seq = mirror_body(seq)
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
        raise DemoFormatError(
            f"{_where(seq)}: the 7-DoF arm needs {arm}-hand keypoints ({HAND_DIRECTION_KEYPOINT}) in every frame"
            + ("; the readers carry right-hand keypoints only" if arm == "left" else "")
        )
    bad = ~(np.isfinite(shoulder).all(1) & np.isfinite(elbow).all(1) & np.isfinite(wrist).all(1))
    if bad.any():
        listed = ", ".join(str(i) for i in np.flatnonzero(bad)[:20])
        raise DemoFormatError(
            f"{_where(seq)}: frames {listed}{' ...' if bad.sum() > 20 else ''} lack a torso or {arm}-arm keypoint "
            f"({', '.join(fit_keypoints(arm))}); fill the gaps first"
        )
    upper = elbow - shoulder
    fore = wrist - elbow
    upper_len, fore_len = np.linalg.norm(upper, axis=1), np.linalg.norm(fore, axis=1)
    if (upper_len < 1e-6).any() or (fore_len < 1e-6).any():
        frame = int(np.flatnonzero((upper_len < 1e-6) | (fore_len < 1e-6))[0])
        raise DemoFormatError(f"{_where(seq)}: frame {frame}: elbow coincides with the shoulder or the wrist")
    u, f_world = upper / upper_len[:, None], fore / fore_len[:, None]
    elbow_flexion = np.arccos(np.clip(np.sum(u * f_world, axis=1), -1.0, 1.0))
    spec = HumanArmSpec(
        upper_arm=_median_length(upper_len, "upper arm", seq),
        forearm=_median_length(fore_len, "forearm", seq),
        hand=_median_length(np.linalg.norm(hand - wrist, axis=1), "hand", seq)
        if dof == 7
        else HumanArmSpec.hand,
        dof=dof,
    )
    hand_used = hand if dof == 7 else None
    arm_allowance, hand_allowance = _allowances(elbow, wrist, hand_used, spec, JUMP_GAIN, JUMP_FLOOR_RAD)
    pitch_raw, yaw_raw, shoulder_conditioning = _fit_shoulder(u, f_world, FIT_STEP_SHARE * arm_allowance)
    pitch, yaw = _clip(pitch_raw, "shoulder_pitch"), _clip(yaw_raw, "shoulder_yaw")
    r_upper = _rot_y(pitch) @ _rot_z(yaw)
    humeral_raw, flexion_raw, elbow_conditioning = _fit_elbow(
        _in_frame(r_upper, f_world), FIT_STEP_SHARE * arm_allowance, rest_elbow_roll
    )
    humeral, flexion = _clip(humeral_raw, "elbow_roll"), _clip(flexion_raw, "elbow_yaw")
    raw = [pitch_raw, yaw_raw, humeral_raw, flexion_raw]
    clipped = [pitch, yaw, humeral, flexion]
    held = (shoulder_conditioning < SHOULDER_BAND[1]) | (elbow_conditioning < ELBOW_BAND[1])
    notes = [
        "shoulder_roll held at its rest value 0: with shoulder, elbow and wrist keypoints it is not "
        "separable from elbow_roll (humeral rotation)"
    ]
    shoulder_singularity = "the shoulder singularity (upper arm along the shoulder pitch axis: out to the side or across the chest)"
    band_notes = [
        _band_note(shoulder_conditioning, SHOULDER_BAND, shoulder_singularity, "shoulder_pitch"),
        _band_note(elbow_conditioning, ELBOW_BAND, "a straight elbow", "elbow_roll"),
    ]
    if dof == 7:
        r_fore = r_upper @ _rot_x(humeral) @ _rot_z(flexion)
        w_pitch_raw, w_yaw_raw, wrist_conditioning = _fit_wrist(
            _unit(_in_frame(r_fore, hand - wrist)), FIT_STEP_SHARE * (arm_allowance + hand_allowance)
        )
        raw += [w_pitch_raw, w_yaw_raw]
        clipped += [_clip(w_pitch_raw, "wrist_pitch"), _clip(w_yaw_raw, "wrist_yaw")]
        held |= wrist_conditioning < WRIST_BAND[1]
        wrist_singularity = "the wrist singularity (hand along the wrist pitch axis)"
        band_notes.append(_band_note(wrist_conditioning, WRIST_BAND, wrist_singularity, "wrist_pitch"))
    q = np.column_stack([np.zeros(seq.num_frames)] + clipped)
    clamped = np.any(np.abs(np.column_stack(raw) - q[:, 1:]) > _CLAMP_TOLERANCE, axis=1)
    model = human_arm_model(spec)
    if clamped.any():
        notes.append(
            f"{int(clamped.sum())} of {seq.num_frames} frames had an angle projected into the joint limits"
        )
    notes += [note for note in band_notes if note]
    poses = [model.fk(qt) for qt in q]
    return HumanArmMotion(
        q=q,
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
        hand=hand_used,
        arm=arm,
    )


def _displacement(points: np.ndarray) -> np.ndarray:
    """(T - 1,) distance each point moves into the next frame."""
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


def _allowances(
    elbow: np.ndarray,
    wrist: np.ndarray,
    hand: np.ndarray | None,
    spec: HumanArmSpec,
    gain: float,
    floor: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(T - 1,) joint steps the keypoints' motion explains (see explained_steps): for the arm
    joints, and the extra for the wrist joints (zero without a hand)."""
    arm = gain * (_displacement(elbow) + _displacement(wrist)) / min(spec.upper_arm, spec.forearm) + floor
    extra = (
        np.zeros_like(arm)
        if hand is None
        else gain * (_displacement(wrist) + _displacement(hand)) / spec.hand
    )
    return arm, extra


def explained_steps(
    motion: HumanArmMotion, gain: float = JUMP_GAIN, floor: float = JUMP_FLOOR_RAD
) -> np.ndarray:
    """(T, dof) largest joint step (rad) into each frame that the keypoints' motion explains.

    Shoulder and elbow joints: ``gain`` x (|d elbow| + |d wrist|) / the shorter arm segment +
    ``floor``; wrist joints add the same term for the wrist and hand keypoints over the hand length.
    A step this large is what a fit conditioned no worse than 1 / ``gain`` needs; frame 0 is inf.
    """
    hand = motion.hand if motion.q.shape[1] == 7 else None
    arm, extra = _allowances(motion.elbow, motion.wrist, hand, motion.spec, gain, floor)
    allowed = np.repeat(arm[:, None], motion.q.shape[1], axis=1)
    allowed[:, 5:] += extra[:, None]
    return np.vstack([np.full((1, allowed.shape[1]), np.inf), allowed])


def unexplained_jumps(
    motion: HumanArmMotion,
    q: np.ndarray | None = None,
    gain: float = JUMP_GAIN,
    floor: float = JUMP_FLOOR_RAD,
) -> np.ndarray:
    """Frames whose joint step is larger than the keypoints' motion explains (:func:`explained_steps`).

    ``q`` defaults to the fit's ``motion.q``; another (T, n) joint sequence made from it (a robot's
    q_target) is held to the largest allowance of each frame.
    """
    allowed = explained_steps(motion, gain, floor)
    if q is None:
        steps = np.abs(np.diff(motion.q, axis=0))
        over = (steps > allowed[1:]).any(axis=1)
    else:
        q = np.asarray(q, dtype=float)
        if q.shape[0] != motion.num_frames:
            raise ValueError(f"q has {q.shape[0]} frames, the motion {motion.num_frames}")
        over = np.abs(np.diff(q, axis=0)).max(axis=1, initial=0.0) > allowed[1:].max(axis=1)
    return np.flatnonzero(over) + 1
