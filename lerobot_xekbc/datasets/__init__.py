"""Our datasets as LeRobot datasets: the feature names the stages share and the one reader.

Import-light: LeRobot loads only when a dataset is read.
"""

from lerobot_xekbc.datasets.reader import (
    ACTION,
    ENVIRONMENT_STATE,
    EXTRA_PREFIX,
    PREVIOUS_STATE,
    PROVENANCE_FILE,
    STATE,
    TIMESTAMP,
    X_IMK,
    DatasetError,
    DatasetInfo,
    is_dataset,
    open_dataset,
    read_frames,
    read_info,
    read_provenance,
)

__all__ = [
    "ACTION",
    "ENVIRONMENT_STATE",
    "EXTRA_PREFIX",
    "PREVIOUS_STATE",
    "PROVENANCE_FILE",
    "STATE",
    "TIMESTAMP",
    "X_IMK",
    "DatasetError",
    "DatasetInfo",
    "is_dataset",
    "open_dataset",
    "read_frames",
    "read_info",
    "read_provenance",
]
