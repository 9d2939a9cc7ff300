"""Demonstrator input: every supported capture format becomes one :class:`Body25Sequence`.

Sequences are in metres, in a right-handed Z-up world frame; missing keypoints have confidence 0
and NaN coordinates. :func:`load_demo` picks the reader from the path.
"""

from lerobot_xekbc.skeleton.azure_kinect import azure_kinect_from_dict, read_azure_kinect
from lerobot_xekbc.skeleton.body25 import (
    BODY25_NAMES,
    HAND_NAMES,
    NUM_HAND_KEYPOINTS,
    NUM_KEYPOINTS,
    TORSO_KEYPOINTS,
    Body25Sequence,
    Keypoint,
    Provenance,
    hand_index,
    hand_to_torso_frame,
    index,
    points_in_torso_frame,
    to_torso_frame,
    torso_frames,
)
from lerobot_xekbc.skeleton.bvh import parse_bvh, read_bvh
from lerobot_xekbc.skeleton.gaps import FILLED_CONFIDENCE, REQUIRED_KEYPOINTS, fill_gaps, smooth
from lerobot_xekbc.skeleton.io import SUPPORTED_FORMATS, detect_format, load_demo
from lerobot_xekbc.skeleton.openpose import read_openpose_folder, write_openpose_folder
from lerobot_xekbc.skeleton.trc import read_trc, write_trc

__all__ = [
    "BODY25_NAMES",
    "FILLED_CONFIDENCE",
    "HAND_NAMES",
    "NUM_HAND_KEYPOINTS",
    "NUM_KEYPOINTS",
    "REQUIRED_KEYPOINTS",
    "SUPPORTED_FORMATS",
    "TORSO_KEYPOINTS",
    "Body25Sequence",
    "Keypoint",
    "Provenance",
    "azure_kinect_from_dict",
    "detect_format",
    "fill_gaps",
    "hand_index",
    "hand_to_torso_frame",
    "index",
    "load_demo",
    "parse_bvh",
    "points_in_torso_frame",
    "read_azure_kinect",
    "read_bvh",
    "read_openpose_folder",
    "read_trc",
    "smooth",
    "to_torso_frame",
    "torso_frames",
    "write_openpose_folder",
    "write_trc",
]
