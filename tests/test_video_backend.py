"""LeRobot's video decoder stays unprobed (and quiet) for our datasets, which hold no video, and keeps
its own choice, warning included, for a dataset with video."""

from __future__ import annotations

import importlib
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

from dataset_builders import BuildOptions, build_datasets
from lerobot_xekbc.datasets.reader import read_frames, read_info
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.sim.reference import load_reference
from lerobot_xekbc.video_backend import NO_VIDEO_BACKEND, has_video, video_backend

DTYPES = st.sampled_from(["float32", "int64", "string", "image", "video", "bool"])


def _torchcodec_loads() -> bool:
    try:
        importlib.import_module("torchcodec")
    except (ImportError, OSError, RuntimeError):
        return False
    return True


def _decoder_messages(caplog: pytest.LogCaptureFixture, captured: str) -> list[str]:
    messages = [r.getMessage() for r in caplog.records] + [captured]
    return [m for m in messages if "torchcodec" in m]


@pytest.fixture(scope="module")
def nao_dataset(tmp_path_factory) -> Path:  # noqa: ANN001
    root = tmp_path_factory.mktemp("video_backend")
    options = BuildOptions(progress=False, segments=((0.0, 1.0),))
    return build_datasets([bundled_demo()], ["nao"], root, options).datasets["nao"]


@given(st.dictionaries(st.text(min_size=1, max_size=8), st.fixed_dictionaries({"dtype": DTYPES}), max_size=6))
def test_pyav_is_named_exactly_when_no_feature_is_a_video(features: dict) -> None:
    expected = any(spec["dtype"] == "video" for spec in features.values())
    assert has_video(features) == expected
    assert video_backend(features) == (None if expected else NO_VIDEO_BACKEND)


def test_building_and_loading_our_dataset_probes_no_decoder(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, capfd: pytest.CaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG)
    options = BuildOptions(progress=False, segments=((0.0, 1.0),))
    root = build_datasets([bundled_demo()], ["nao"], tmp_path, options).datasets["nao"]
    meta = LeRobotDatasetMetadata("local/xekbc_nao", root=root)
    assert not meta.video_keys
    dataset = LeRobotDataset("local/xekbc_nao", root=root, video_backend=video_backend(meta.features))
    frame = dataset[len(dataset) - 1]
    assert frame["observation.state"].shape == (5,) and len(dataset) == meta.total_frames > 0
    info = read_info(root)  # the project's one reader, and the simulator's reference through it
    assert len(read_frames(info, ["observation.state"])["observation.state"]) == meta.total_frames
    assert load_reference(root, 0).steps > 0
    assert _decoder_messages(caplog, capfd.readouterr().err) == []


def test_a_dataset_with_video_keeps_lerobots_choice_and_its_warning(
    tmp_path: Path, nao_dataset: Path
) -> None:
    camera = {"dtype": "video", "shape": (8, 8, 3), "names": ["height", "width", "channels"]}
    meta = LeRobotDatasetMetadata.create(
        "local/with_video",
        fps=30,
        features={"observation.images.cam": camera},
        root=tmp_path / "v",
        use_videos=True,
    )
    assert meta.video_keys == ["observation.images.cam"]
    assert video_backend(meta.features) is None
    # LeRobot warns about its decoder once per process: load in a fresh one, with LeRobot's choice
    load = (
        "from lerobot.datasets.lerobot_dataset import LeRobotDataset; "
        f"LeRobotDataset('local/xekbc_nao', root={str(nao_dataset)!r}, video_backend=None)"
    )
    run = subprocess.run(
        [sys.executable, "-c", load], capture_output=True, text=True, env=os.environ | {"HF_HUB_OFFLINE": "1"}
    )
    assert run.returncode == 0, run.stderr[-2000:]
    if _torchcodec_loads():
        assert "torchcodec" not in run.stderr
    else:  # the decoder LeRobot would use for video cannot load here: its warning still says so
        assert "'torchcodec' is installed but cannot be loaded" in run.stderr


def test_a_broken_dataset_still_fails_loudly(nao_dataset: Path, tmp_path: Path) -> None:
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(nao_dataset, broken)
    for data in (broken / "data").rglob("*.parquet"):
        data.write_bytes(b"not parquet")
    meta = LeRobotDatasetMetadata("local/xekbc_nao", root=broken)
    with pytest.raises(Exception, match=r"(?i)dataset|parquet"):
        LeRobotDataset("local/xekbc_nao", root=broken, video_backend=video_backend(meta.features))
