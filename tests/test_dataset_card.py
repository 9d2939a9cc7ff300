"""The dataset card carries the front matter the Hub reads to list a LeRobot robotics dataset."""

from __future__ import annotations

from pathlib import Path

from huggingface_hub import DatasetCard

from dataset_builders.card import TAGS, write_card


def test_the_card_front_matter_is_what_the_hub_parses(tmp_path: Path) -> None:
    root = tmp_path / "xekbc_so101"
    root.mkdir()
    path = write_card(root, "Right-arm motion retargeted to the SO-101.", "so101")
    card = DatasetCard.load(path)  # huggingface_hub's own parser of README front matter
    data = card.data.to_dict()
    assert data["task_categories"] == ["robotics"] and data["license"] == "apache-2.0"
    assert data["tags"][0] == "LeRobot" and set(TAGS) <= set(data["tags"]) and "so101" in data["tags"]
    assert data["configs"] == [{"config_name": "default", "data_files": "data/*/*.parquet"}]
    assert card.text.lstrip().startswith("# xekbc_so101\n\nRight-arm motion retargeted to the SO-101.")
