"""Outputs under ``--out``: names that would escape it, collisions, kills and failures at every step of
replacing an output, leftovers of killed runs, full or read-only disks and files where folders belong."""

from __future__ import annotations

import copy
import errno
import functools
import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dataset_builders.build as build
from dataset_builders.build import BuildOptions, write_datasets
from dataset_builders.episodes import EpisodeJob, convert
from lerobot_xekbc.cli.main import main
from lerobot_xekbc.demonstration import DemonstrationOptions
from lerobot_xekbc.demonstration.synthetic import synthesize_demo
from lerobot_xekbc.outputs import (
    STEPS,
    OutputPathError,
    OutputSet,
    StaleOutputWarning,
    clean_stale,
    repo_id_parts,
    safe_child,
)
from lerobot_xekbc.resources import robot_cards_dir, robots_dir
from lerobot_xekbc.retarget.retarget import RetargetParams
from lerobot_xekbc.skeleton import write_trc

ROOT = Path(__file__).resolve().parents[1]


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")) if root.exists() else []


def _run(args: list[str], capsys) -> tuple[int, list[str]]:  # noqa: ANN001
    """Exit status and the stderr lines of one command, progress bars left out."""
    code = main([str(a) for a in args])
    lines = capsys.readouterr().err.replace("\r", "\n").splitlines()
    return code, [line for line in lines if line.strip() and "%|" not in line]


@pytest.fixture(scope="module")
def demo_trc(tmp_path_factory) -> Path:  # noqa: ANN001
    sequence = synthesize_demo("circle", frames=40, laps=0.5, seed=0).sequence
    return write_trc(sequence, tmp_path_factory.mktemp("inputs") / "demo.trc", units="mm")


@pytest.fixture(scope="module")
def episode(demo_trc: Path):  # noqa: ANN201
    """The small demo retargeted once to NAO and AMIR, for tests that only write datasets."""
    return convert(
        EpisodeJob(str(demo_trc), ("nao", "amir"), None, (), DemonstrationOptions(), RetargetParams())
    )


def _card(folder: Path, name: str, file: str = "card.toml") -> Path:
    """A copy of NAO's card under another ``name``, pointing at the bundled URDF."""
    text = (robot_cards_dir() / "nao.toml").read_text()
    lines = [
        f"name = {json.dumps(name)}"
        if line.startswith("name =")
        else f"urdf = {json.dumps(str(robots_dir() / 'nao_v6_right_arm.urdf'))}"
        if line.startswith("urdf =")
        else line
        for line in text.splitlines()
    ]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / file).write_text("\n".join(lines) + "\n")
    return folder / file


def _dataset_task(root: Path) -> str:
    """The task of a whole dataset: info and data present, loadable by LeRobot, frames as announced."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    assert (root / "meta" / "info.json").is_file() and list((root / "data").glob("*/*.parquet"))
    dataset = LeRobotDataset(f"local/{root.name}", root=root)
    assert len(dataset) == dataset.meta.total_frames > 0
    return json.loads((root / "meta" / "xekbc.json").read_text())["task"]


# names and repo ids -----------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=st.sampled_from("ab./\\_-~\x00 é"), max_size=12))
def test_safe_child_never_leaves_out(tmp_path_factory, relpath: str) -> None:  # noqa: ANN001
    out = tmp_path_factory.getbasetemp() / "safe_child_out"
    try:
        path = safe_child(out, relpath, "name")
    except OutputPathError as error:
        assert str(error).startswith(f"name {relpath!r}") and "\n" not in str(error)
        return
    assert path.resolve().is_relative_to(out.resolve()) and path != out
    assert all(part not in ("", ".", "..") and not part.startswith(".") for part in relpath.split("/"))


@pytest.mark.parametrize(
    "repo_id", ["../escaped_nao", "/abs/nao", "local/../../x", "local/", "/x", "a/b/c", "a\\b", "local/.x"]
)
def test_repo_ids_must_be_owner_slash_name(repo_id: str) -> None:
    with pytest.raises(OutputPathError, match="must look like 'owner/name'"):
        repo_id_parts(repo_id)
    assert repo_id_parts("me/xekbc_nao.v2") == ("me", "xekbc_nao.v2")


def test_two_robots_on_one_repo_id_are_refused_before_any_work(
    tmp_path: Path, demo_trc: Path, capsys, monkeypatch
) -> None:  # noqa: ANN001
    monkeypatch.setattr(build, "_convert_all", lambda *a: pytest.fail("converted demos before refusing"))
    out = tmp_path / "out"
    code, err = _run(
        [
            "build-dataset",
            demo_trc,
            "--robot",
            "nao",
            "--robot",
            "amir",
            "--out",
            out,
            "--repo-id",
            "local/shared",
        ],
        capsys,
    )
    assert code == 2 and len(err) == 1
    assert "'nao' and 'amir'" in err[0] and "local/shared" in err[0] and "{robot}" in err[0]
    twin = _card(tmp_path / "cards", "nao")  # another card file with the name of a bundled card
    code, err = _run(["build-dataset", demo_trc, "--robot", "nao", "--robot", twin, "--out", out], capsys)
    assert code == 2 and len(err) == 1 and f"'nao' and '{twin}'" in err[0]
    assert not out.exists()


HOSTILE_CARD_NAMES = ["../../evil", "/abs", "a/b", "..", ""]
HOSTILE_REPO_IDS = [
    "../escaped_{robot}",
    "{abs}/{robot}",
    "local/../../x",
    "local/{bogus}",
    "local/{0}",
    "local/{robot",
]


@pytest.mark.parametrize(
    ("command", "hostile"),
    [
        *(("retarget", name) for name in HOSTILE_CARD_NAMES),
        *(("build-dataset", name) for name in HOSTILE_CARD_NAMES),
        *(("joint-matrix", name) for name in HOSTILE_CARD_NAMES),
        *(("repo-id", rid) for rid in HOSTILE_REPO_IDS),
    ],
)
def test_hostile_names_write_nothing_outside_out(
    command: str, hostile: str, tmp_path: Path, demo_trc: Path, capsys
) -> None:  # noqa: ANN001
    parent = tmp_path / "parent"
    out = parent / "deep" / "out"
    parent.mkdir()
    (parent / "bystander.txt").write_text("kept")
    card = _card(tmp_path / "cards", hostile) if command != "repo-id" else None
    args = {
        "retarget": ["retarget", demo_trc, "--robot", card, "--out", out, "--no-rrd"],
        "build-dataset": [
            "build-dataset",
            demo_trc,
            "--robot",
            card,
            "--out",
            out,
            "--repo-id",
            "local/{robot}",
        ],
        "joint-matrix": ["joint-matrix", "--robot", card, "--json"],
        "repo-id": [
            "build-dataset",
            demo_trc,
            "--robot",
            "nao",
            "--out",
            out,
            "--repo-id",
            hostile.replace("{abs}", str(tmp_path / "abs")),
        ],
    }[command]
    before = _tree(tmp_path)
    code, err = _run(args, capsys)
    if command == "joint-matrix":  # prints, writes nothing: must not fail with a traceback
        assert code in (0, 2)
    else:
        assert code == 2
    assert len(err) <= 1 and (code == 0 or len(err) == 1)
    after = [p for p in _tree(tmp_path) if p not in before]
    outside = [p for p in after if not (tmp_path / p).resolve().is_relative_to(out.resolve())]
    assert outside == [], outside
    assert (parent / "bystander.txt").read_text() == "kept"
    assert not Path("/abs").exists() and not Path("/evil").exists()


def test_a_hostile_card_name_is_refused_by_the_writers_themselves(
    tmp_path: Path, demo_trc: Path, episode, monkeypatch
) -> None:  # noqa: ANN001
    """Even a card that got past the card reader cannot make retarget or a dataset leave ``out``."""
    import lerobot_xekbc.retarget.run as run
    from lerobot_xekbc.demonstration import load_demonstration
    from lerobot_xekbc.kinematics import load_card

    evil = copy.copy(load_card("nao"))
    object.__setattr__(evil, "name", "../../evil")  # what a card reader without name checks would let through
    monkeypatch.setattr(run, "load_card", lambda spec: evil)
    monkeypatch.setattr(run, "retarget", lambda *a, **k: pytest.fail("retargeted before checking the name"))
    with pytest.raises(OutputPathError, match=r"robot card name '\.\./\.\./evil' must be a single name"):
        run.retarget_all(load_demonstration(demo_trc), ["nao"], tmp_path / "a" / "out", record=False)
    monkeypatch.setattr(build, "load_card", lambda spec: evil)
    with pytest.raises(OutputPathError, match="local/xekbc_../../evil"):
        write_datasets([episode], ["nao"], tmp_path / "a" / "out", BuildOptions(progress=False))
    assert _tree(tmp_path) == []


# --out that cannot be written ------------------------------------------------------------------------
@pytest.mark.parametrize("command", ["build-dataset", "retarget", "sim-eval", "gap", "demo"])
def test_out_that_is_a_file_is_one_line(command: str, tmp_path: Path, demo_trc: Path, capsys) -> None:  # noqa: ANN001
    target = tmp_path / "taken"
    target.write_text("a file")
    for out in (target, target / "sub"):
        args = {
            "build-dataset": ["build-dataset", demo_trc, "--robot", "nao", "--out", out],
            "retarget": ["retarget", demo_trc, "--robot", "nao", "--out", out],
            "sim-eval": ["sim-eval", "--replay", "--dataset", tmp_path, "--out", out],
            "gap": ["gap", demo_trc, "--robot", "nao", "--out", out],
            "demo": ["demo", "--out", out],
        }[command]
        code, err = _run(args, capsys)
        assert code == 2 and len(err) == 1 and f"--out {out}: " in err[0] and "not a folder" in err[0]
    assert target.read_text() == "a file" and _tree(tmp_path) == ["taken"]


def _refuse_writes_under(folder: Path, monkeypatch) -> str:  # noqa: ANN001
    """Make ``folder`` read-only: by its mode when that stops this user (not root), else by failing
    every folder or file creation under it with EROFS, as a read-only mount does. Returns the reason."""
    folder.chmod(0o555)
    try:
        (folder / ".probe").mkdir()
    except PermissionError:
        return os.strerror(errno.EACCES)
    (folder / ".probe").rmdir()
    folder.chmod(0o755)
    inside = folder.resolve()

    def refuse(original):  # noqa: ANN001, ANN202
        @functools.wraps(original)
        def wrapper(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
            if Path(self).resolve().is_relative_to(inside):
                raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
            return original(self, *args, **kwargs)

        return wrapper

    monkeypatch.setattr(pathlib.Path, "mkdir", refuse(pathlib.Path.mkdir))
    monkeypatch.setattr(pathlib.Path, "open", refuse(pathlib.Path.open))
    return os.strerror(errno.EROFS)


def test_a_read_only_out_is_one_line_and_leaves_nothing(
    tmp_path: Path, demo_trc: Path, capsys, monkeypatch
) -> None:  # noqa: ANN001
    out = tmp_path / "out"
    out.mkdir()
    reason = _refuse_writes_under(out, monkeypatch)
    try:
        code, err = _run(["retarget", demo_trc, "--robot", "nao", "--out", out, "--no-rrd"], capsys)
    finally:
        out.chmod(0o755)
    assert code == 2 and len(err) == 1 and str(out) in err[0] and err[0].endswith(reason)
    assert _tree(out) == []


def test_a_full_disk_keeps_the_previous_results_and_names_the_file(
    tmp_path: Path, demo_trc: Path, capsys, monkeypatch
) -> None:  # noqa: ANN001
    out = tmp_path / "out"
    code, _ = _run(["retarget", demo_trc, "--robot", "nao", "--out", out, "--no-rrd"], capsys)
    assert code == 0
    before = {name: (out / name).read_bytes() for name in _tree(out)}
    assert {"nao.npz", "metrics.json", "ee_trajectories.png", "joint_angles.png"} == set(before)

    def full(stream, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        stream.write(b"PK\x03\x04 half an archive")  # what a write that runs out of space leaves
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np, "savez_compressed", full)
    code, err = _run(["retarget", demo_trc, "--robot", "nao", "--out", out, "--no-rrd"], capsys)
    assert code == 2 and len(err) == 1
    assert str(out / "nao.npz") in err[0] and err[0].endswith(os.strerror(errno.ENOSPC))
    assert {
        name: (out / name).read_bytes() for name in _tree(out)
    } == before  # old results whole, no leftovers


def test_a_failure_while_moving_datasets_in_puts_every_robot_back(
    tmp_path: Path, episode, capsys, monkeypatch
) -> None:  # noqa: ANN001
    """All or nothing across robots: the second robot's move fails (read-only), the first is put back."""
    out = tmp_path / "out"
    write_datasets([episode], ["nao", "amir"], out, BuildOptions(task="old", progress=False))
    rename = os.rename

    def failing(src, dst, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        if ".xekbc_amir.partial-" in str(src):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(src), str(dst))
        return rename(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "rename", failing)
    with pytest.raises(OSError) as raised:
        write_datasets([episode], ["nao", "amir"], out, BuildOptions(task="new", force=True, progress=False))
    monkeypatch.setattr(os, "rename", rename)
    assert raised.value.errno == errno.EROFS
    assert [_dataset_task(out / "local" / f"xekbc_{robot}") for robot in ("nao", "amir")] == ["old", "old"]
    assert sorted(os.listdir(out / "local")) == ["xekbc_amir", "xekbc_nao"]


# replacing an output: failures and kills at every step ---------------------------------------------
@pytest.mark.parametrize("step", STEPS)
def test_a_failure_at_any_replacement_step_leaves_a_whole_dataset(
    step: str, tmp_path: Path, episode, monkeypatch
) -> None:  # noqa: ANN001
    out = tmp_path / "out"
    write_datasets([episode], ["nao"], out, BuildOptions(task="old", progress=False))
    seen = []

    def fail(at: str, destination: Path) -> None:
        seen.append(at)
        if at == step:
            raise RuntimeError(f"failed after {at}")

    monkeypatch.setattr(build, "OutputSet", functools.partial(OutputSet, hook=fail))
    with pytest.raises(RuntimeError, match=step):
        write_datasets([episode], ["nao"], out, BuildOptions(task="new", force=True, progress=False))
    assert seen[-1] == step
    assert _dataset_task(out / "local" / "xekbc_nao") == ("new" if step == "old-removed" else "old")
    assert os.listdir(out / "local") == ["xekbc_nao"]  # nothing staged or moved aside is left


def test_a_kill_at_any_replacement_step_leaves_old_or_new_and_the_next_run_cleans_up(
    tmp_path: Path, episode, monkeypatch
) -> None:  # noqa: ANN001
    """The disk as a SIGKILL would leave it after each step (copied from inside the hook) always holds
    a whole dataset once the next run has cleaned up, and the next run says what it cleaned."""
    out = tmp_path / "out"
    write_datasets([episode], ["nao"], out, BuildOptions(task="old", progress=False))
    snapshots = tmp_path / "killed"

    def snapshot(at: str, destination: Path) -> None:
        shutil.copytree(out, snapshots / at, symlinks=True)

    monkeypatch.setattr(build, "OutputSet", functools.partial(OutputSet, hook=snapshot))
    write_datasets([episode], ["nao"], out, BuildOptions(task="new", force=True, progress=False))
    monkeypatch.undo()
    assert sorted(os.listdir(snapshots)) == sorted(STEPS)
    for step in STEPS:
        local = snapshots / step / "local"
        leftovers = [name for name in os.listdir(local) if name != "xekbc_nao"]
        assert leftovers and all(name.startswith(".xekbc_nao.") for name in leftovers)
        visible = local / "xekbc_nao"
        if step == "moved-aside":  # between the two renames: the old one is aside, nothing visible yet
            assert not visible.exists()
        else:
            assert _dataset_task(visible) == ("old" if step == "staged" else "new")
        with pytest.warns(StaleOutputWarning, match="interrupted") as warned:
            clean_stale(local)
        assert len(warned) == 1 and all(
            name in str(warned[0].message) for name in leftovers if ".old-" not in name
        )
        assert os.listdir(local) == ["xekbc_nao"]
        assert _dataset_task(visible) == ("old" if step in ("staged", "moved-aside") else "new")


def test_the_next_build_puts_back_a_dataset_a_killed_build_had_moved_aside(
    tmp_path: Path, episode, monkeypatch
) -> None:  # noqa: ANN001
    out = tmp_path / "out"
    write_datasets([episode], ["nao"], out, BuildOptions(task="old", progress=False))
    killed = tmp_path / "killed"

    def snapshot(at: str, destination: Path) -> None:
        if at == "moved-aside":
            shutil.copytree(out, killed, symlinks=True)

    monkeypatch.setattr(build, "OutputSet", functools.partial(OutputSet, hook=snapshot))
    write_datasets([episode], ["nao"], out, BuildOptions(task="new", force=True, progress=False))
    monkeypatch.undo()
    assert not (killed / "local" / "xekbc_nao").exists()
    with (
        pytest.warns(StaleOutputWarning, match="put back xekbc_nao"),
        pytest.raises(build.DatasetExistsError, match="already exist"),
    ):  # put back, so kept without --force
        write_datasets([episode], ["nao"], killed, BuildOptions(task="newer", progress=False))
    assert _dataset_task(killed / "local" / "xekbc_nao") == "old"
    write_datasets([episode], ["nao"], killed, BuildOptions(task="newer", force=True, progress=False))
    assert _dataset_task(killed / "local" / "xekbc_nao") == "newer"
    assert os.listdir(killed / "local") == ["xekbc_nao"]


KILLED_RUN = """
import os, signal, sys
from pathlib import Path
from lerobot_xekbc.outputs import OutputSet

destination, step = Path(sys.argv[1]), sys.argv[2]
def kill(at, path):
    if at == step:
        os.kill(os.getpid(), signal.SIGKILL)
with OutputSet(hook=kill) as outputs:
    staged = outputs.stage(destination)
    staged.mkdir()
    for i in range(3):
        (staged / f"part{i}.txt").write_text("new")
"""


@pytest.mark.parametrize("step", STEPS)
def test_a_process_killed_at_any_step_leaves_old_or_new(step: str, tmp_path: Path) -> None:
    destination = tmp_path / "parent" / "result"
    destination.mkdir(parents=True)
    for i in range(3):
        (destination / f"part{i}.txt").write_text("old")
    script = textwrap.dedent(KILLED_RUN)
    result = subprocess.run(
        [sys.executable, "-c", script, str(destination), step], capture_output=True, text=True, cwd=ROOT
    )
    assert result.returncode == -9, result.stderr
    with pytest.warns(StaleOutputWarning):
        clean_stale(destination.parent)
    assert os.listdir(destination.parent) == ["result"]
    contents = {(destination / f"part{i}.txt").read_text() for i in range(3)}
    assert contents == ({"old"} if step in ("staged", "moved-aside") else {"new"})


def test_a_live_run_s_staging_is_left_alone(tmp_path: Path) -> None:
    with OutputSet() as first:
        staged = first.stage(tmp_path / "a.txt")
        staged.write_text("a")
        with OutputSet() as second:  # another run writing into the same folder meanwhile
            second.stage(tmp_path / "b.txt").write_text("b")
        assert staged.read_text() == "a"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt"]


# sim-eval: weights and banners ---------------------------------------------------------------------
def test_missing_or_truncated_weights_are_one_line(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    from safetensors.numpy import save_file

    from lerobot_xekbc.sim.checkpoint import check_weights

    checkpoint = tmp_path / "pretrained_model"
    checkpoint.mkdir()
    (checkpoint / "config.json").write_text(json.dumps({"type": "xekbc_ibc"}))
    weights = checkpoint / "model.safetensors"
    code, err = _run(["sim-eval", "--policy", checkpoint, "--out", tmp_path / "out"], capsys)
    assert code == 2 and len(err) == 1 and f"{weights}: not found" in err[0]
    save_file(
        {"w": np.arange(64, dtype=np.float32).reshape(8, 8), "b": np.zeros(8, dtype=np.float32)}, str(weights)
    )
    assert check_weights(checkpoint) == weights
    whole = weights.read_bytes()
    for cut in (len(whole) - 4, 60, 5, 0):
        weights.write_bytes(whole[:cut])
        code, err = _run(["sim-eval", "--policy", checkpoint, "--out", tmp_path / "out"], capsys)
        assert code == 2 and len(err) == 1 and str(weights) in err[0] and "truncated" in err[0], err
    assert not (tmp_path / "out").exists()


def test_sim_eval_errors_come_without_the_pybullet_banner(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-m",
        "lerobot_xekbc.cli.main",
        "sim-eval",
        "--replay",
        "--dataset",
        str(tmp_path / "none"),
        "--out",
        str(tmp_path / "out"),
    ]
    result = subprocess.run(
        command, capture_output=True, text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "pybullet" not in result.stderr, result.stderr
