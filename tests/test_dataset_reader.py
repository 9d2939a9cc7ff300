"""The one dataset reader on LeRobot's own classes, and the stages that read through it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_xekbc.datasets import (
    ACTION,
    PROVENANCE_FILE,
    STATE,
    X_IMK,
    DatasetError,
    is_dataset,
    read_frames,
    read_info,
    read_provenance,
)
from lerobot_xekbc.errors import XekbcError

JOINTS = ["j1", "j2", "j3"]
LENGTHS = (7, 4, 9)
LIMITS = {"lower": [-1.0, None, -2.0], "upper": [1.0, 2.5, None], "velocity": [1.0, 1.0, 1.0]}


def _episode(e: int, n: int) -> dict[str, np.ndarray]:
    """Distinct values per episode and frame, so any reordering or mixing shows."""
    t = np.arange(n, dtype=np.float32)[:, None]
    q = 100 * e + t + np.array([0.0, 0.25, 0.5], np.float32)
    pose = np.concatenate((q, np.zeros((n, 4), np.float32)), axis=1)
    return {STATE: q, ACTION: q + 1, X_IMK: pose}


def _write(root: Path, provenance: dict | None) -> Path:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        STATE: {"dtype": "float32", "shape": (3,), "names": JOINTS},
        ACTION: {"dtype": "float32", "shape": (3,), "names": JOINTS},
        X_IMK: {"dtype": "float32", "shape": (7,), "names": ["x", "y", "z", "qx", "qy", "qz", "qw"]},
    }
    dataset = LeRobotDataset.create(
        "local/toy", 15, features, root=root, robot_type="toybot", use_videos=False
    )
    for e, n in enumerate(LENGTHS):
        columns = _episode(e, n)
        for t in range(n):
            dataset.add_frame({key: value[t] for key, value in columns.items()} | {"task": f"task {e % 2}"})
        dataset.save_episode()
    dataset.finalize()
    if provenance is not None:
        (root / PROVENANCE_FILE).write_text(json.dumps(provenance))
    return root


@pytest.fixture(scope="module")
def toy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    provenance = {"robot": {"name": "toy_arm"}, "joint_limits": LIMITS}
    return _write(tmp_path_factory.mktemp("reader") / "toy", provenance)


def test_the_info_comes_from_lerobot_and_the_provenance_file(toy: Path) -> None:
    info = read_info(toy)
    assert info.repo_id == "local/toy" and info.fps == 15.0 and info.episodes == 3
    assert info.joint_names == tuple(JOINTS) and info.robot == "toy_arm" and info.robot_type == "toybot"
    assert set(info.tasks) == {"task 0", "task 1"}
    assert info.joint_limits() == ([-1.0, -np.inf, -2.0], [1.0, 2.5, np.inf])
    assert info.meta.total_frames == sum(LENGTHS) and STATE in info.meta.stats


def test_every_frame_reads_back_in_episode_and_frame_order(toy: Path) -> None:
    frames = read_frames(read_info(toy), (STATE, ACTION, X_IMK))
    for key in (STATE, ACTION, X_IMK):
        np.testing.assert_array_equal(
            frames[key], np.concatenate([_episode(e, n)[key] for e, n in enumerate(LENGTHS)])
        )
    np.testing.assert_array_equal(frames["episode_index"], np.repeat(np.arange(3), LENGTHS))
    np.testing.assert_array_equal(frames["frame_index"], np.concatenate([np.arange(n) for n in LENGTHS]))


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(0, 2), min_size=1, max_size=3, unique=True))
def test_any_set_of_episodes_reads_back_exactly_those_frames(toy: Path, episodes: list[int]) -> None:
    frames = read_frames(read_info(toy), (STATE,), episodes=episodes)
    wanted = sorted(episodes)
    np.testing.assert_array_equal(
        frames[STATE], np.concatenate([_episode(e, LENGTHS[e])[STATE] for e in wanted])
    )
    assert set(frames["episode_index"]) == set(wanted)


def test_a_dataset_built_elsewhere_has_no_provenance(tmp_path: Path, toy: Path) -> None:
    root = tmp_path / "plain"
    shutil.copytree(toy, root)
    (root / PROVENANCE_FILE).unlink()
    info = read_info(root)
    assert info.provenance == {} and info.robot is None and info.joint_limits() is None
    assert info.robot_type == "toybot"


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda root: shutil.rmtree(root), r"not a LeRobotDataset \(no meta/info.json\)"),
        (lambda root: (root / "meta" / "info.json").write_text("{"), "cannot read the dataset's metadata"),
        (lambda root: (root / PROVENANCE_FILE).write_text("[1, 2"), "xekbc.json: not readable as JSON"),
        (lambda root: (root / PROVENANCE_FILE).write_text("[1, 2]"), "xekbc.json: expected a JSON object"),
    ],
)
def test_a_damaged_dataset_is_refused_in_one_line_naming_it(
    tmp_path: Path, toy: Path, damage, message
) -> None:  # noqa: ANN001
    root = tmp_path / "damaged"
    shutil.copytree(toy, root)
    damage(root)
    with pytest.raises(DatasetError, match=message) as error:
        read_info(root)
    assert len(str(error.value).splitlines()) == 1 and str(root) in str(error.value)
    assert isinstance(error.value, XekbcError)


def test_a_missing_feature_or_episode_is_named(toy: Path) -> None:
    info = read_info(toy)
    with pytest.raises(DatasetError, match="has no 'observation.environment_state' feature"):
        read_frames(info, ("observation.environment_state",))
    with pytest.raises(DatasetError, match="episode 3 does not exist \\(the dataset has 3 episodes\\)"):
        read_frames(info, (STATE,), episodes=[3])


def test_folders_and_provenance_without_a_dataset(tmp_path: Path) -> None:
    assert not is_dataset(tmp_path) and read_provenance(tmp_path) == {}


def test_the_simulator_reference_and_the_gap_read_through_the_reader(toy: Path) -> None:
    from lerobot_xekbc.embodiment.run import dataset_trajectories
    from lerobot_xekbc.sim.reference import load_reference

    reference = load_reference(toy, episode=2)
    episode = _episode(2, LENGTHS[2])
    np.testing.assert_array_equal(reference.states, episode[STATE])
    np.testing.assert_array_equal(reference.actions, episode[ACTION])
    np.testing.assert_array_equal(reference.positions, episode[X_IMK][:, :3])
    assert reference.robot == "toy_arm" and reference.task == "task 0" and reference.fps == 15.0
    robot, fps, episodes = dataset_trajectories(toy)
    assert robot == "toy_arm" and fps == 15.0 and [len(q) for _, q in episodes] == list(LENGTHS)
    np.testing.assert_array_equal(episodes[1][1], _episode(1, LENGTHS[1])[STATE])
