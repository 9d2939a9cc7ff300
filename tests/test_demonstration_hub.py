"""Demonstrations shared on the Hub: pushed with ``xekbc push-demo``, read back by repo id.

The Hub is stood in for by an ``HfApi`` whose uploads become commits laid out as
``huggingface_hub.snapshot_download`` leaves them in the cache (``refs/main`` -> ``snapshots/<commit>``);
reading back goes through the real ``snapshot_download`` with ``HF_HUB_OFFLINE=1``, so nothing
touches the network and the cache is what the loader finds.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import huggingface_hub
import numpy as np
import pytest
import yaml
from rig_fixtures import build_scene, write_toml

from lerobot_xekbc.cli.build_dataset_cmd import DATASET_SMOOTHING
from lerobot_xekbc.cli.main import build_parser, main
from lerobot_xekbc.cli.triangulate_cmd import demonstration_from_args
from lerobot_xekbc.demonstration import DemonstrationOptions, hub, load_demonstration, prepare
from lerobot_xekbc.demonstration.hub import (
    MANIFEST_NAME,
    HubDemoError,
    fetch_demonstration,
    load_shared_demonstration,
    push_demonstration,
)
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.retarget import retarget
from lerobot_xekbc.skeleton import write_openpose_folder, write_trc
from lerobot_xekbc.skeleton.multiview import TriangulationOptions, triangulate_views


class CacheHub:
    """``HfApi`` stand-in: each upload is a commit of exactly the uploaded folder (as ``delete_patterns``
    asks), written where ``snapshot_download`` looks for it in the cache."""

    def __init__(self, cache: Path) -> None:
        self.cache = cache
        self.calls: list[tuple[str, dict]] = []

    def storage(self, repo_id: str) -> Path:
        return self.cache / f"datasets--{repo_id.replace('/', '--')}"

    def files(self, repo_id: str) -> list[str]:
        ref = self.storage(repo_id) / "refs" / "main"
        if not ref.exists():
            return []
        snapshot = self.storage(repo_id) / "snapshots" / ref.read_text()
        return sorted(p.relative_to(snapshot).as_posix() for p in snapshot.rglob("*") if p.is_file())

    def api(self, token: str | None = None) -> CacheHub:  # HfApi(token=...)
        return self

    def create_repo(self, repo_id: str, **kwargs) -> SimpleNamespace:  # noqa: ANN003
        self.calls.append(("create_repo", {"repo_id": repo_id, **kwargs}))
        return SimpleNamespace(repo_id=repo_id)

    def list_repo_files(self, repo_id: str, **kwargs) -> list[str]:  # noqa: ANN003
        self.calls.append(("list_repo_files", {"repo_id": repo_id, **kwargs}))
        return self.files(repo_id)

    def upload_folder(self, *, repo_id: str, folder_path: Path, **kwargs) -> SimpleNamespace:  # noqa: ANN003
        self.calls.append(("upload_folder", {"repo_id": repo_id, **kwargs}))
        digest = hashlib.sha1()
        for p in sorted(Path(folder_path).rglob("*")):
            if p.is_file():
                digest.update(p.relative_to(folder_path).as_posix().encode() + p.read_bytes())
        commit = digest.hexdigest()
        shutil.copytree(folder_path, self.storage(repo_id) / "snapshots" / commit, dirs_exist_ok=True)
        (self.storage(repo_id) / "refs").mkdir(parents=True, exist_ok=True)
        (self.storage(repo_id) / "refs" / "main").write_text(commit)
        return SimpleNamespace(
            commit_url=f"https://huggingface.co/datasets/{repo_id}/commit/{commit}", oid=commit
        )


@pytest.fixture
def fake_hub(tmp_path: Path, monkeypatch) -> CacheHub:  # noqa: ANN001
    assert huggingface_hub.constants.HF_HUB_OFFLINE  # set in conftest: no request can leave
    stand_in = CacheHub(tmp_path / "hf-cache")
    monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_CACHE", str(stand_in.cache))
    monkeypatch.setattr(hub, "HfApi", stand_in.api)
    return stand_in


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("rig")
    scene = build_scene(root, frames=30)
    write_toml(root / "calibration.toml", scene.cams)
    (scene.folders[0] / "cam01.mp4").write_bytes(b"not uploaded")  # a video beside the keypoints
    return scene, root / "calibration.toml"


def _q(result) -> dict[str, np.ndarray]:  # noqa: ANN001
    return {"target": result.q_target, "ik": result.ik.q, "jam": result.jam.q, "imk": result.imk.q}


def _assert_same_retargeting(a, b) -> None:  # noqa: ANN001
    qa, qb = _q(retarget(a, "nao")), _q(retarget(b, "nao"))
    for name in qa:
        np.testing.assert_array_equal(qa[name], qb[name], err_msg=name)


def _front_matter(card: str) -> dict:
    assert card.startswith("---\n")
    return yaml.safe_load(card.split("---\n")[1])


def test_camera_folders_pushed_and_read_back_retarget_alike(rig, fake_hub: CacheHub, capsys) -> None:
    scene, calibration = rig
    offsets = ",".join(map(str, scene.offsets))
    folders = [str(f) for f in scene.folders]
    args = ["push-demo", *folders, "--calibration", str(calibration), "--offsets", offsets]
    assert main([*args, "--repo-id", "someone/rig"]) == 0
    printed = capsys.readouterr().out
    assert "pushed 4 camera folders and their calibration (30 frames at 30 fps" in printed
    files = fake_hub.files("someone/rig")
    assert {MANIFEST_NAME, "README.md", "calibration/calibration.toml"} <= set(files)
    assert sum(f.startswith("cameras/cam04/") for f in files) == 30
    assert not [f for f in files if f.endswith(".mp4")]  # only what the readers read
    create = dict(fake_hub.calls)["create_repo"]
    assert create["repo_type"] == "dataset" and create["private"] is False

    shared = fetch_demonstration("hub:someone/rig")
    assert [p.name for p in shared.paths] == ["cam01", "cam02", "cam03", "cam04"]
    assert shared.offsets == scene.offsets and shared.fps == 30.0
    card = (shared.root / "README.md").read_text()
    front = _front_matter(card)
    assert {"lerobot_xekbc", "openpose", "multi-view"} <= set(front["tags"])
    assert front["task_categories"] == ["robotics"]
    for text in (
        "30 at 30 fps",
        "`cameras/cam01` (1920x1080), 30 files",
        "calibration translations",
        "hub:someone/rig",
    ):
        assert text.replace("calibration translations", "translations in m") in card, text

    original = prepare(
        triangulate_views(scene.folders, calibration, TriangulationOptions(offsets=scene.offsets)).sequence,
        DemonstrationOptions(),
        "rig",
    )
    _assert_same_retargeting(original, load_shared_demonstration("hub:someone/rig"))
    # the command line's reader of a demonstration path (retarget, demo-info) does the same
    parsed = build_parser().parse_args(["retarget", "hub:someone/rig", "--robot", "nao", "--out", "x"])
    _assert_same_retargeting(original, demonstration_from_args(parsed.path, parsed, "retarget"))

    assert main(["demo-info", "hub:someone/rig", "--json"]) == 0
    shared_info = json.loads(capsys.readouterr().out)
    assert (
        main(["demo-info", *folders, "--calibration", str(calibration), "--offsets", offsets, "--json"]) == 0
    )
    direct = json.loads(capsys.readouterr().out)
    assert {k: v for k, v in shared_info.items() if k != "path"} == {
        k: v for k, v in direct.items() if k != "path"
    }


def test_a_3d_capture_pushed_and_read_back_retargets_alike(tmp_path: Path, fake_hub: CacheHub) -> None:
    sequence = synthesize_demo("circle", 40, 60.0, 1.0, 1.70, 0.004, 1, False, 3).sequence
    folder = tmp_path / "circle60"
    write_openpose_folder(sequence, folder, prefix="circle60", units="mm", up="z")
    pushed = push_demonstration([folder], "someone/circle60", fps=60)
    assert pushed.manifest["fps"] == 60.0 and pushed.manifest["frames"] == 40
    assert pushed.url.startswith("https://huggingface.co/datasets/someone/circle60")
    original = load_demonstration(folder, DemonstrationOptions(reader_options={"fps": 60.0}))
    shared = load_shared_demonstration("hub:someone/circle60")
    assert shared.motion.fps == 60.0  # the rate OpenPose files lack travels with the share
    _assert_same_retargeting(original, shared)
    card = (fetch_demonstration("hub:someone/circle60").root / "README.md").read_text()
    assert "40 at 60 fps" in card and "units decided as mm" in card
    assert {"lerobot_xekbc", "openpose"} <= set(_front_matter(card)["tags"])

    trc = tmp_path / "circle.trc"
    write_trc(sequence, trc)
    push_demonstration([trc], "someone/circle_trc")
    shared_trc = fetch_demonstration("hub:someone/circle_trc")
    assert shared_trc.paths[0].name == "circle.trc" and shared_trc.reader_options == {}
    _assert_same_retargeting(load_demonstration(trc), load_shared_demonstration("hub:someone/circle_trc"))
    for url in ("hf://datasets/someone/circle_trc", str(Path("hf://datasets/someone/circle_trc"))):
        assert fetch_demonstration(url).paths == shared_trc.paths  # the Hub's URL form names it too
    # pushed again, the repo holds the new version only
    push_demonstration([folder], "someone/circle_trc", fps=60)
    assert not [f for f in fake_hub.files("someone/circle_trc") if f.endswith(".trc")]


def test_build_dataset_and_triangulate_read_a_shared_capture(
    rig, fake_hub: CacheHub, tmp_path: Path, capsys
) -> None:
    from lerobot_xekbc.datasets import read_frames, read_info

    scene, calibration = rig
    push_demonstration(scene.folders, "someone/rig", calibration=calibration, offsets=scene.offsets)
    out = tmp_path / "datasets"
    assert main(["build-dataset", "hub:someone/rig", "--robot", "nao", "--out", str(out)]) == 0
    info = read_info(out / "local" / "xekbc_nao")
    state = read_frames(info, ["observation.state"])["observation.state"]
    original = prepare(
        triangulate_views(scene.folders, calibration, TriangulationOptions(offsets=scene.offsets)).sequence,
        DemonstrationOptions(smoothing_hz=DATASET_SMOOTHING),  # build-dataset's own default
        "rig",
    )
    np.testing.assert_allclose(
        state, retarget(original, "nao").imk.q[:-1], atol=1e-6
    )  # the last is an action
    assert main(["triangulate", "hub:someone/rig", "--out", str(tmp_path / "tri")]) == 0
    report = json.loads((tmp_path / "tri" / "triangulation_report.json").read_text())
    assert report["frames"] == 30 and report["options"]["offsets"] == list(scene.offsets)
    capsys.readouterr()


def test_what_cannot_be_shared_or_fetched_is_refused_in_one_line(
    rig, fake_hub: CacheHub, tmp_path: Path, capsys
) -> None:
    scene, calibration = rig
    with pytest.raises(
        HubDemoError, match=r"hub:someone/absent: not in the Hugging Face cache and HF_HUB_OFFLINE"
    ):
        fetch_demonstration("hub:someone/absent")
    with pytest.raises(HubDemoError, match=r"must look like 'owner/name'"):
        fetch_demonstration("hub:no-owner")
    with pytest.raises(HubDemoError, match=r"2 paths given; a shared demonstration is one capture"):
        push_demonstration(scene.folders[:2], "someone/two")
    with pytest.raises(HubDemoError, match=r"camera folders cam01 are given twice by name"):
        push_demonstration([scene.folders[0], scene.folders[0]], "someone/two", calibration=calibration)
    # a repo holding something else: refused unless --force, and nothing is uploaded
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.csv").write_text("a,b\n")
    fake_hub.upload_folder(repo_id="someone/taken", folder_path=other)
    push = ["push-demo", *map(str, scene.folders), "--calibration", str(calibration)]
    code = main([*push, "--offsets", ",".join(map(str, scene.offsets)), "--repo-id", "someone/taken"])
    err = capsys.readouterr().err
    assert code == 2 and "holds other files (data.csv, ...) and no shared demonstration" in err
    assert len(err.strip().splitlines()) == 1 and fake_hub.files("someone/taken") == ["data.csv"]
    with pytest.raises(HubDemoError, match=r"not a demonstration shared with xekbc push-demo"):
        fetch_demonstration("hub:someone/taken")
    # a manifest naming a file outside the repo
    evil = tmp_path / "evil"
    evil.mkdir()
    (evil / MANIFEST_NAME).write_text(
        json.dumps(
            {"lerobot_xekbc_demonstration": 1, "kind": "capture", "fps": 30, "path": "../../etc/passwd"}
        )
    )
    fake_hub.upload_folder(repo_id="someone/evil", folder_path=evil)
    with pytest.raises(HubDemoError, match=r"xekbc_demo.json: 'path' '\.\./\.\./etc/passwd'"):
        fetch_demonstration("hub:someone/evil")
    # camera folders are not a 3D capture for triangulate to refuse, but a 3D capture is
    sequence = synthesize_demo("line", 20, 30.0, 1.0, 1.70, 0.0, 0, False, 3).sequence
    write_trc(sequence, tmp_path / "line.trc")
    push_demonstration([tmp_path / "line.trc"], "someone/line")
    assert main(["triangulate", "hub:someone/line", "--out", str(tmp_path / "t")]) == 2
    assert "hub:someone/line: a shared 3D capture (trc), not camera folders" in capsys.readouterr().err
