"""Publish built datasets on the Hugging Face Hub through LeRobot's own ``push_to_hub``."""

from __future__ import annotations

from pathlib import Path

from dataset_builders.card import PAPER, TAGS
from lerobot_xekbc.datasets import open_dataset, read_info


def push_dataset(root: Path, repo_id: str, private: bool = False, description: str | None = None) -> None:
    """Upload one dataset folder; LeRobot creates the repo, uploads, writes the card and tags v3.0."""
    dataset = open_dataset(read_info(root, repo_id))
    text = description if description is not None else (root / "README.md").read_text().split("\n", 2)[-1]
    dataset.push_to_hub(tags=TAGS, private=private, dataset_description=text, paper=PAPER)
