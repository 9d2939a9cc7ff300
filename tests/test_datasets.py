"""dataset_builders: demos -> per-robot LeRobotDatasets, read back with LeRobot's own code."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from rrd_tools import entity_frames

from dataset_builders import BuildOptions, build_datasets
from dataset_builders.build import DatasetExistsError
from lerobot_xekbc.demonstration import load_demonstration
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.errors import XekbcError
from lerobot_xekbc.resources import bundled_demo
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.skeleton import write_openpose_folder, write_trc

ROBOTS = ["nao", "amir", "mh5", "lbr"]
QUIET = BuildOptions(progress=False)


def _column(dataset, key: str) -> np.ndarray:  # noqa: ANN001
    return np.stack(dataset.hf_dataset.with_format("numpy")[key])


@pytest.fixture(scope="module")
def paper_datasets(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("datasets")
    report = build_datasets([bundled_demo()], ROBOTS, root, QUIET)
    return root, report


@pytest.fixture()
def small_demos(tmp_path: Path) -> list[Path]:
    demos = []
    for seed, motion in enumerate(("circle", "line")):
        seq = synthesize_demo(motion, frames=40, laps=0.5, seed=seed).sequence
        if seed == 0:
            demos.append(write_openpose_folder(seq, tmp_path / "demo_circle")[0].parent)
        else:
            demos.append(write_trc(seq, tmp_path / "demo_line.trc", units="mm"))
    return demos


def test_the_four_paper_datasets_reload_offline_and_equal_the_retargeting(paper_datasets) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, report = paper_datasets
    demo = load_demonstration(bundled_demo())
    for robot in ROBOTS:
        repo_id = report.repo_ids[robot]
        assert report.datasets[robot] == root / repo_id
        dataset = LeRobotDataset(repo_id, root=root / repo_id)
        result = retarget(demo, robot)
        assert dataset.meta.robot_type == robot and dataset.fps == 30 and dataset.num_episodes == 1
        assert dataset.num_frames == result.num_frames - 1
        assert dataset.meta.features["observation.state"]["names"] == list(result.joint_names)
        np.testing.assert_allclose(_column(dataset, "observation.state"), result.imk.q[:-1], atol=1e-6)
        np.testing.assert_allclose(_column(dataset, "action"), result.imk.q[1:], atol=1e-6)
        np.testing.assert_allclose(_column(dataset, "xekbc.q_ik"), result.ik.q[:-1], atol=1e-6)
        np.testing.assert_allclose(_column(dataset, "xekbc.q_target"), result.q_target[:-1], atol=1e-6)
        np.testing.assert_allclose(
            _column(dataset, "xekbc.x_imk")[:, :3], result.imk.positions[:-1], atol=1e-6
        )
        np.testing.assert_allclose(_column(dataset, "xekbc.human_q"), result.human_q[:-1], atol=1e-6)
        frame = dataset[10]
        assert frame["task"] == QUIET.task
        np.testing.assert_allclose(frame["observation.state"].numpy(), result.imk.q[10], atol=1e-6)
        meta = json.loads((root / repo_id / "meta" / "xekbc.json").read_text())
        assert meta["joint_matrix"] and meta["joint_limits"]["lower"] == result.lower.tolist()
        assert meta["motion"] == "imk" and meta["episodes"][0]["demo"].endswith("circle")
        card = (root / repo_id / "README.md").read_text()
        assert robot in card and "observation.state" in card


def test_only_state_previous_state_and_action_reach_policies(paper_datasets) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    root, report = paper_datasets
    meta = LeRobotDatasetMetadata(report.repo_ids["lbr"], root=root / report.repo_ids["lbr"])
    assert set(dataset_to_policy_features(meta.features)) == {
        "observation.state",
        "observation.xekbc_previous_state",
        "action",
    }


def test_previous_state_column_equals_lerobots_two_frame_window(paper_datasets) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, report = paper_datasets
    repo_id = report.repo_ids["amir"]
    single = LeRobotDataset(repo_id, root=root / repo_id)
    window = LeRobotDataset(
        repo_id, root=root / repo_id, delta_timestamps={"observation.state": [-1 / single.fps, 0]}
    )
    starts = 0
    for i in range(len(single)):
        frame, pair = single[i], window[i]["observation.state"]
        assert torch.equal(frame["observation.xekbc_previous_state"], pair[0]), i
        assert torch.equal(frame["observation.state"], pair[1]), i
        starts += int(torch.equal(pair[0], pair[1]) and frame["frame_index"] == 0)
    assert starts == single.num_episodes  # an episode's first frame is its own previous state


def test_lerobot_dataset_viz_writes_a_recording(paper_datasets, tmp_path: Path) -> None:  # noqa: ANN001
    root, report = paper_datasets
    repo_id = report.repo_ids["nao"]
    result = subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-dataset-viz"),
            "--repo-id",
            repo_id,
            "--root",
            str(root / repo_id),
            "--episode-index",
            "0",
            "--save",
            "1",
            "--output-dir",
            str(tmp_path),
            "--num-workers",
            "0",
        ],
        capture_output=True,
        text=True,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    frames = entity_frames(tmp_path / "local_xekbc_nao_episode_0.rrd", timeline="frame_index")
    np.testing.assert_array_equal(frames["/state"], np.arange(299))
    np.testing.assert_array_equal(frames["/action"], np.arange(299))


def test_a_dataset_trains_with_lerobot_act(tmp_path: Path, small_demos) -> None:  # noqa: ANN001
    options = BuildOptions(progress=False, environment_state=True)
    report = build_datasets(small_demos[:1], ["nao"], tmp_path / "ds", options)
    out = tmp_path / "train"
    result = subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-train"),
            "--policy.type=act",
            "--dataset.repo_id=local/xekbc_nao",
            f"--dataset.root={report.datasets['nao']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--steps=2",
            "--save_freq=2",
            "--batch_size=4",
            "--num_workers=0",
            f"--output_dir={out}",
            "--policy.chunk_size=5",
            "--policy.n_action_steps=5",
            "--policy.dim_model=32",
            "--policy.n_heads=2",
            "--policy.dim_feedforward=64",
            "--policy.n_encoder_layers=1",
            "--policy.n_decoder_layers=1",
            "--policy.latent_dim=4",
        ],
        capture_output=True,
        text=True,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert (out / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()


def test_segments_resampling_and_parallel_workers(tmp_path: Path, small_demos) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    serial = build_datasets(small_demos, ["mh5"], tmp_path / "serial", BuildOptions(progress=False))
    parallel = build_datasets(
        small_demos, ["mh5"], tmp_path / "parallel", BuildOptions(progress=False, num_workers=2)
    )
    a = LeRobotDataset("local/xekbc_mh5", root=serial.datasets["mh5"])
    b = LeRobotDataset("local/xekbc_mh5", root=parallel.datasets["mh5"])
    assert a.num_episodes == 2 and a.num_frames == 2 * 39
    np.testing.assert_array_equal(_column(a, "action"), _column(b, "action"))
    options = BuildOptions(progress=False, fps=15, segments=((0.0, 1.0), (1.0, 1.3)))
    segmented = build_datasets(small_demos[:1], ["nao"], tmp_path / "segments", options)
    c = LeRobotDataset("local/xekbc_nao", root=segmented.datasets["nao"])
    assert c.fps == 15 and c.num_episodes == 2
    assert (
        c.meta.episodes["length"][0] == 14 and c.meta.episodes["length"][1] == 4
    )  # 15 and 5 frames, minus one


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")) if root.exists() else []


def test_a_corrupt_demo_stops_the_build_or_is_skipped_by_name(tmp_path: Path, small_demos) -> None:  # noqa: ANN001
    bad = tmp_path / "broken.trc"
    bad.write_text("PathFileType\t4\t(X/Y/Z)\tbroken.trc\nnot a header\n")
    out = tmp_path / "out"
    with pytest.raises(XekbcError, match="broken.trc"):
        build_datasets([*small_demos, bad], ["nao"], out, QUIET)
    assert _listing(out) == []
    report = build_datasets([*small_demos, bad], ["nao"], out, BuildOptions(progress=False, skip_bad=True))
    assert list(report.skipped) == [str(bad)] and report.episodes == 2
    assert (out / "local" / "xekbc_nao" / "meta" / "info.json").is_file()


def test_unknown_robot_and_existing_output(tmp_path: Path, small_demos) -> None:  # noqa: ANN001
    with pytest.raises(XekbcError, match="unknown robot 'walle'"):
        build_datasets(small_demos, ["nao", "walle"], tmp_path / "x", QUIET)
    assert not (tmp_path / "x").exists()
    build_datasets(small_demos[:1], ["nao"], tmp_path / "y", QUIET)
    before = (tmp_path / "y" / "local" / "xekbc_nao" / "meta" / "info.json").read_bytes()
    with pytest.raises(DatasetExistsError, match="already exist"):
        build_datasets(small_demos, ["nao"], tmp_path / "y", QUIET)
    assert (tmp_path / "y" / "local" / "xekbc_nao" / "meta" / "info.json").read_bytes() == before
    report = build_datasets(small_demos, ["nao"], tmp_path / "y", BuildOptions(progress=False, force=True))
    assert report.episodes == 2


def test_an_interrupted_build_leaves_nothing_behind(tmp_path: Path, small_demos, monkeypatch) -> None:  # noqa: ANN001
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    calls = {"n": 0}
    original = LeRobotDataset.save_episode

    def interrupted(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    monkeypatch.setattr(LeRobotDataset, "save_episode", interrupted)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        build_datasets(small_demos, ["nao"], out, QUIET)
    assert calls["n"] == 2
    assert _listing(out) in ([], ["local"])  # the parent folder may remain, no dataset or partial folder


def test_push_to_hub_goes_through_lerobot_with_the_v3_tag(
    paper_datasets, monkeypatch, tmp_path: Path
) -> None:  # noqa: ANN001
    import huggingface_hub
    import lerobot.datasets.lerobot_dataset as lerobot_dataset

    from dataset_builders.hub import push_dataset

    calls: list[tuple[str, dict]] = []

    class RecordingApi:
        def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
            pass

        def __getattr__(self, name: str):  # noqa: ANN204
            def record(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
                if name == "upload_folder":
                    kwargs["files"] = _listing(Path(kwargs["folder_path"]))
                calls.append((name, kwargs))

            return record

    cards: list[tuple[str, str]] = []
    monkeypatch.setattr(lerobot_dataset, "HfApi", RecordingApi)
    monkeypatch.setattr(
        huggingface_hub.RepoCard,
        "push_to_hub",
        lambda self, repo_id, **kw: cards.append((repo_id, str(self))),
    )
    root, report = paper_datasets
    copy = tmp_path / "mh5"
    shutil.copytree(report.datasets["mh5"], copy)
    push_dataset(copy, "someone/xekbc_mh5", private=True)
    names = [name for name, _ in calls]
    assert names[0] == "create_repo" and "upload_folder" in names and names[-1] == "create_tag"
    create = dict(calls)["create_repo"]
    assert (
        create["repo_id"] == "someone/xekbc_mh5"
        and create["private"] is True
        and create["repo_type"] == "dataset"
    )
    upload = dict(calls)["upload_folder"]
    assert upload["repo_id"] == "someone/xekbc_mh5" and Path(upload["folder_path"]) == copy
    assert {"meta/info.json", "meta/xekbc.json", "meta/stats.json", "README.md"} <= set(upload["files"])
    assert any(f.startswith("data/chunk-000/") for f in upload["files"])
    assert dict(calls)["create_tag"]["tag"] == "v3.0"
    assert cards and cards[0][0] == "someone/xekbc_mh5"
    assert (
        "MOTOMAN MH5" in cards[0][1]
        and "imitation kinematics" in cards[0][1]
        and "lerobot_xekbc" in cards[0][1]
    )


def test_build_dataset_command(tmp_path: Path, small_demos) -> None:  # noqa: ANN001
    command = [
        sys.executable,
        "-m",
        "lerobot_xekbc.cli.main",
        "build-dataset",
        *map(str, small_demos),
        "--robot",
        "amir",
        "--out",
        str(tmp_path / "out"),
        "--repo-id",
        "me/demo_{robot}",
    ]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "me" / "demo_amir" / "meta" / "info.json").is_file()
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 2 and "already exist" in again.stderr and "Traceback" not in again.stderr
    local_push = subprocess.run([*command[:-2], "--push-to-hub", "--force"], capture_output=True, text=True)
    assert local_push.returncode == 2 and "needs a --repo-id" in local_push.stderr


def test_build_dataset_defaults_to_the_cut_off_of_the_capture_and_a_velocity_over_0_4_s(
    tmp_path: Path, capsys
) -> None:  # noqa: ANN001
    """Without options a capture is low-passed at the cut-off chosen from it and the previous-state
    column holds q_(t-12) at 30 fps; train-config gives the policy the same span."""
    from lerobot_xekbc.cli.main import main
    from lerobot_xekbc.datasets import PREVIOUS_STATE, read_frames, read_info
    from lerobot_xekbc.demonstration import AUTO_SMOOTHING, DemonstrationOptions, load_demonstration
    from lerobot_xekbc.retarget import retarget

    demo = tmp_path / "capture"
    assert main(["make-demo", str(demo), "--frames", "90"]) == 0
    assert main(["build-dataset", str(demo), "--robot", "nao", "--out", str(tmp_path / "out")]) == 0
    root = tmp_path / "out" / "local" / "xekbc_nao"
    info = read_info(root)
    assert info.fps == 30 and info.velocity_frames == 12
    provenance = json.loads((root / "meta" / "xekbc.json").read_text())
    assert provenance["demonstration_options"]["smoothing_hz"] == AUTO_SMOOTHING
    assert any("chosen from the keypoints" in note for note in provenance["episodes"][0]["source"]["notes"])
    frames = read_frames(info, ["observation.state", PREVIOUS_STATE])
    q = retarget(load_demonstration(demo, DemonstrationOptions(smoothing_hz=AUTO_SMOOTHING)), "nao").imk.q
    np.testing.assert_allclose(frames["observation.state"], q[:-1], atol=1e-6)
    np.testing.assert_allclose(frames[PREVIOUS_STATE][12:], q[:-13], atol=1e-6)
    config = tmp_path / "nao.json"
    capsys.readouterr()
    assert main(["train-config", str(root), "--template", "demo", "--out", str(config)]) == 0
    assert json.loads(config.read_text())["policy"]["velocity_frames"] == 12


def test_build_dataset_refuses_a_one_frame_demo_in_one_line(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """A demo too short for one (state, action) episode is a one-line error naming it; nothing is written."""
    from lerobot_xekbc.cli.main import main

    demo = tmp_path / "one"
    assert main(["make-demo", str(demo), "--frames", "30"]) == 0
    for path in sorted(demo.glob("*_keypoints.json"))[1:]:
        path.unlink()
    capsys.readouterr()
    assert main(["build-dataset", str(demo), "--robot", "nao", "--out", str(tmp_path / "out")]) == 2
    err = [
        line for line in capsys.readouterr().err.splitlines() if line.startswith("xekbc ")
    ]  # not the progress bar
    assert len(err) == 1 and "1 frame(s)" in err[0] and str(demo) in err[0]
    assert not (tmp_path / "out").exists()
