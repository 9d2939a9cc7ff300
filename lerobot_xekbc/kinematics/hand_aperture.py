"""How far the demonstrator's hand is open: the thumb-index aperture of OpenPose's 21 hand keypoints.

The aperture is the distance from the thumb tip to the index tip over the palm length (wrist to
middle knuckle), so it does not depend on the hand's size or the capture's units. It becomes an
opening fraction for a gripper: 0 at :data:`CLOSED_APERTURE` or less (tips touching), 1 at
:data:`OPEN_APERTURE` or more (thumb and index spread about one palm length apart), linear between.
Frames where a keypoint is missing take the opening of the nearest frames that have one.
"""

from __future__ import annotations

import numpy as np

from lerobot_xekbc.skeleton.body25 import Body25Sequence, hand_index

CLOSED_APERTURE = 0.2  # thumb-index distance / palm length of a closed pinch
OPEN_APERTURE = 1.0  # ... of an open hand
_POINTS = ("ThumbTip", "IndexTip", "Wrist", "MiddleMCP")


def hand_aperture(sequence: Body25Sequence) -> np.ndarray | None:
    """(T,) thumb-index distance over palm length per frame, NaN where a keypoint is missing;
    None when the sequence carries no hand keypoints."""
    hand = sequence.hand_right
    if hand is None:
        return None
    thumb, index, wrist, knuckle = (hand[:, hand_index(name), :3] for name in _POINTS)
    seen = np.all(hand[:, [hand_index(name) for name in _POINTS], 3] > 0, axis=1)
    palm = np.linalg.norm(knuckle - wrist, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.linalg.norm(index - thumb, axis=1) / palm
    ratio[~seen | ~np.isfinite(ratio) | (palm <= 0)] = np.nan
    return ratio


def gripper_opening(sequence: Body25Sequence) -> np.ndarray | None:
    """(T,) opening fraction 0 (closed) .. 1 (open) from the hand's aperture, gaps filled from the
    nearest frames; None when the sequence has no hand keypoints or none of its frames shows them."""
    ratio = hand_aperture(sequence)
    if ratio is None:
        return None
    seen = np.flatnonzero(np.isfinite(ratio))
    if not seen.size:
        return None
    frames = np.arange(len(ratio))
    filled = np.interp(frames, seen, ratio[seen])
    return np.clip((filled - CLOSED_APERTURE) / (OPEN_APERTURE - CLOSED_APERTURE), 0.0, 1.0)
