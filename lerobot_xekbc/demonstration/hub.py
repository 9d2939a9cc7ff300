"""Demonstrations shared on the Hugging Face Hub as dataset repos: published with a card, fetched by repo id.

A repo holds one demonstration, as its files were given:

- a 3D capture: ``capture/<name>`` (an OpenPose 3D folder, a TRC, BVH or Azure Kinect file);
- the OpenPose 2D folders of calibrated cameras: ``cameras/<name>/`` per camera and the calibration
  as ``calibration/<name>`` (a TOML, JSON or Qualisys .qca.txt file, or a folder of OpenPose XML files).

Beside them, ``xekbc_demo.json`` (the manifest: which kind, the paths, frame rate, frame offsets and
the reader options the capture was read with) and ``README.md`` (the card: format, cameras, fps,
units and how to load it, with the Hub's front matter). A demonstration is read as every command
reads it before anything is uploaded, so what is published loads.

``hub:USER/NAME`` (or ``hub:USER/NAME@REVISION``) names a shared demonstration wherever a path is
accepted; :func:`fetch_demonstration` gets it with ``huggingface_hub.snapshot_download`` into the
Hugging Face cache, so once fetched it loads again with ``HF_HUB_OFFLINE=1``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from huggingface_hub import DatasetCardData, HfApi, snapshot_download
from huggingface_hub.errors import (
    GatedRepoError,
    HfHubHTTPError,
    LocalEntryNotFoundError,
    RepositoryNotFoundError,
    RevisionNotFoundError,
)

from lerobot_xekbc import __version__
from lerobot_xekbc.demonstration.load import Demonstration, DemonstrationOptions, load_demonstration, prepare
from lerobot_xekbc.errors import DemoFormatError
from lerobot_xekbc.outputs import OutputPathError, plain_name, repo_id_parts, safe_child, scratch_folder
from lerobot_xekbc.skeleton import load_demo
from lerobot_xekbc.skeleton.calibration import read_calibration
from lerobot_xekbc.skeleton.io import detect_format
from lerobot_xekbc.skeleton.multiview import TriangulationOptions, triangulate_views
from lerobot_xekbc.skeleton.openpose2d import keypoint_files_2d

HUB_PREFIX = "hub:"
# The Hub's own URL form for a dataset repo; a path type on a command line folds its '//' to '/'.
HF_DATASET_PREFIXES = ("hf://datasets/", "hf:/datasets/")
MANIFEST_NAME = "xekbc_demo.json"
MANIFEST_VERSION = 1
TAGS = ("lerobot_xekbc", "x-ekbc", "human-demonstration", "body25")
FORMAT_TAGS = {
    "openpose": "openpose",
    "openpose_2d": "openpose",
    "trc": "trc",
    "bvh": "bvh",
    "azure_kinect": "azure-kinect",
}
FORMAT_TITLES = {
    "openpose": "OpenPose 3D JSON (`*_keypoints.json` with `pose_keypoints_3d`), one file per frame",
    "trc": "TRC marker file (OpenSim, Pose2Sim)",
    "bvh": "BVH motion capture file",
    "azure_kinect": "Azure Kinect Body Tracking JSON (offline_processor)",
    "openpose_2d": "OpenPose 2D JSON (`*_keypoints.json` with `pose_keypoints_2d`), one folder per camera",
}
# Reader options of a 3D capture that the manifest keeps, so it is read as it was published.
READER_OPTIONS = ("fps", "units", "up", "model")
DEFAULT_FPS = 30.0  # the readers' rate for OpenPose files, which carry none
READER_DEFAULTS = {"fps": DEFAULT_FPS, "units": "auto", "up": "auto", "model": "auto"}


class HubDemoError(DemoFormatError):
    """A demonstration cannot be published or fetched: a bad repo id, an unreachable or missing
    repo, a repo that is not a shared demonstration, or a manifest naming files it does not hold."""


@dataclass(frozen=True)
class SharedDemonstration:
    """A fetched demonstration: its local files (in the Hugging Face cache) and how to read them."""

    repo_id: str
    revision: str | None
    root: Path  # the snapshot folder
    kind: str  # "capture" or "cameras"
    paths: tuple[Path, ...]  # the capture file or folder, or the camera folders in order
    calibration: Path | None
    offsets: tuple[int, ...] | None
    fps: float
    reader_options: dict[str, Any] = field(default_factory=dict)
    manifest: dict[str, Any] = field(default_factory=dict)

    @property
    def reference(self) -> str:
        """``hub:USER/NAME`` (``@REVISION`` when one was asked for)."""
        return f"{HUB_PREFIX}{self.repo_id}" + (f"@{self.revision}" if self.revision else "")


@dataclass(frozen=True)
class PushedDemonstration:
    """What :func:`push_demonstration` uploaded and where."""

    repo_id: str
    url: str
    files: tuple[str, ...]
    manifest: dict[str, Any]


def _prefix(text: object) -> str:
    return next((p for p in (HUB_PREFIX, *HF_DATASET_PREFIXES) if str(text).startswith(p)), "")


def is_hub_reference(text: object) -> bool:
    """True for ``hub:USER/NAME[@REVISION]`` or ``hf://datasets/USER/NAME[@REVISION]`` (a
    demonstration on the Hub, not a local path)."""
    return bool(_prefix(text))


def parse_reference(text: str) -> tuple[str, str | None]:
    """``(repo_id, revision)`` of ``hub:USER/NAME[@REVISION]`` (or its ``hf://datasets/`` form); a
    repo id not 'owner/name' is refused."""
    body = str(text)[len(_prefix(text)) :]
    repo_id, sep, revision = body.partition("@")
    if sep and not revision:
        raise HubDemoError(f"{text}: empty revision after '@'; write hub:USER/NAME or hub:USER/NAME@REVISION")
    try:
        repo_id_parts(repo_id, "Hub demonstration", f"in {text}")
    except OutputPathError as err:
        raise HubDemoError(str(err)) from None
    return repo_id, revision or None


# --- reading what is published ------------------------------------------------------------------


def _plain(path: Path, what: str) -> str:
    """The file or folder name of ``path`` as a repo path part (a plain name), or a refusal naming it."""
    try:
        return plain_name(path.name, f"{what} {path}: the name")
    except OutputPathError as err:
        raise HubDemoError(f"{err}; rename it before publishing") from None


def _note(notes: Sequence[str], start: str, default: str) -> str:
    return next((n for n in notes if n.startswith(start)), default)


def describe_capture(path: Path, format: str | None = None, reader_options: dict | None = None) -> dict:
    """The manifest of a 3D capture, after reading it as the commands do (a capture that does not read
    is refused here, before anything is uploaded)."""
    reader_options = {k: v for k, v in (reader_options or {}).items() if v is not None}
    fmt = format or detect_format(path)
    if fmt == "openpose":
        reader_options.setdefault("fps", DEFAULT_FPS)
    sequence = load_demo(path, fmt, **reader_options)
    notes = sequence.source.notes
    return {
        "kind": "capture",
        "format": fmt,
        "frames": sequence.num_frames,
        "fps": float(sequence.fps),
        "duration_s": round(sequence.num_frames / sequence.fps, 3),
        "units": _note(
            notes, "units", f"units {sequence.source.options.get('units', 'as in the file')}"
        ).split(" (")[0]
        + "; read into metres",
        "hand": sequence.hand_right is not None,
        "reader_options": reader_options,
        "notes": list(notes),
    }


def describe_cameras(
    folders: Sequence[Path], calibration: Path, fps: float | None = None, offsets: Sequence[int] | None = None
) -> dict:
    """The manifest of calibrated camera folders, after triangulating them as the commands do."""
    options = TriangulationOptions(
        fps=DEFAULT_FPS if fps is None else float(fps), offsets=tuple(offsets) if offsets else None
    )
    rig = read_calibration(calibration)
    capture = triangulate_views(folders, rig, options)
    report = capture.report
    cameras = []
    for folder, cam, errors in zip(folders, capture.cameras, report["cameras"], strict=True):
        cameras.append(
            {
                "name": Path(folder).name,
                "calibration_camera": cam.name,
                "image_size": [int(v) for v in cam.size] if cam.size else None,
                "files": len(keypoint_files_2d(folder)),
                "median_reprojection_error_px": errors["error_px_used"]["median"],
            }
        )
    return {
        "kind": "cameras",
        "format": "openpose_2d",
        "frames": report["frames"],
        "fps": options.fps,
        "duration_s": round(report["frames"] / options.fps, 3),
        "units": f"pixels in the camera files; the calibration's translations in {rig.units}",
        "calibration_format": rig.notes[0] if rig.notes else "",
        "keypoint_model": report["model"],
        "hand": capture.sequence.hand_right is not None,
        "cameras": cameras,
        "offsets": list(options.offsets) if options.offsets else None,
        "people_tracked": len(report["person"]["tracks"]),
        "notes": list(report["notes"]),
    }


# --- staging and pushing ------------------------------------------------------------------------


def _copy_files(files: Sequence[Path], folder: Path) -> None:
    folder.mkdir(parents=True)
    for f in files:
        shutil.copy2(f, folder / f.name)


def stage_demonstration(
    paths: Sequence[str | Path],
    folder: Path,
    repo_id: str,
    *,
    calibration: str | Path | None = None,
    fps: float | None = None,
    offsets: Sequence[int] | None = None,
    format: str | None = None,
    reader_options: dict | None = None,
) -> dict:
    """Write the repo's files into the empty ``folder``: the demonstration, ``xekbc_demo.json`` and
    ``README.md``. Returns the manifest. Only the files the readers read are copied (keypoint JSON,
    the calibration), never videos or recordings beside them."""
    repo_id_parts(repo_id)
    paths = [Path(p) for p in paths]
    if not paths:
        raise HubDemoError("no demonstration given to publish")
    if calibration is None:
        if len(paths) > 1:
            raise HubDemoError(
                f"{len(paths)} paths given; a shared demonstration is one capture (file or OpenPose 3D folder), "
                "or the OpenPose 2D folders of several cameras with --calibration FILE"
            )
        path = paths[0]
        options = dict(reader_options or {})
        if fps is not None:
            options["fps"] = fps
        manifest = describe_capture(path, format, options)
        name = _plain(path, "demonstration")
        if path.is_dir():
            _copy_files(sorted(path.glob("*.json")), folder / "capture" / name)
        else:
            (folder / "capture").mkdir(parents=True)
            shutil.copy2(path, folder / "capture" / name)
        manifest["path"] = f"capture/{name}"
    else:
        calibration = Path(calibration)
        names = [_plain(p, "camera folder") for p in paths]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise HubDemoError(
                f"camera folders {', '.join(twice)} are given twice by name; the calibration matches cameras by "
                "their folder names, so each must be distinct"
            )
        manifest = describe_cameras(paths, calibration, fps, offsets)
        for path, name, camera in zip(paths, names, manifest["cameras"], strict=True):
            _copy_files(keypoint_files_2d(path), folder / "cameras" / name)
            camera["folder"] = f"cameras/{name}"
        cal_name = _plain(calibration, "calibration")
        if calibration.is_dir():
            _copy_files(sorted(calibration.glob("*.xml")), folder / "calibration" / cal_name)
        else:
            (folder / "calibration").mkdir(parents=True)
            shutil.copy2(calibration, folder / "calibration" / cal_name)
        manifest["calibration"] = f"calibration/{cal_name}"
    manifest = {
        "lerobot_xekbc_demonstration": MANIFEST_VERSION,
        "lerobot_xekbc_version": __version__,
        "repo_id": repo_id,
        **manifest,
    }
    (folder / MANIFEST_NAME).write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    (folder / "README.md").write_text(demonstration_card(manifest), encoding="utf-8")
    return manifest


def demonstration_card(manifest: dict) -> str:
    """The repo's README: the Hub's front matter (tags, robotics), then what the files are and how to load them."""
    fmt = manifest["format"]
    tags = [*TAGS, FORMAT_TAGS.get(fmt, fmt)]
    if manifest["kind"] == "cameras":
        tags.append("multi-view")
    data = DatasetCardData(
        task_categories=["robotics"],
        tags=tags,
        pretty_name=manifest["repo_id"].split("/")[1],
        viewer=False,
    )
    repo = manifest["repo_id"]
    rows = [
        ("format", FORMAT_TITLES.get(fmt, fmt)),
        ("frames", f"{manifest['frames']} at {manifest['fps']:g} fps ({manifest['duration_s']:g} s)"),
        ("units", manifest["units"]),
        ("right-hand keypoints", "yes" if manifest["hand"] else "no"),
    ]
    if manifest["kind"] == "cameras":
        cams = ", ".join(
            f"`{c['folder']}`"
            + (f" ({c['image_size'][0]}x{c['image_size'][1]})" if c.get("image_size") else "")
            + f", {c['files']} files"
            for c in manifest["cameras"]
        )
        rows += [
            ("cameras", cams),
            ("calibration", f"`{manifest['calibration']}`: {manifest['calibration_format']}"),
            ("keypoint model", manifest["keypoint_model"]),
            ("frame offsets", ", ".join(map(str, manifest["offsets"])) if manifest["offsets"] else "none"),
        ]
        what = (
            f"the OpenPose 2D keypoints of {len(manifest['cameras'])} calibrated cameras, triangulated by "
            "`xekbc` when loaded"
        )
        errors = ", ".join(
            f"{c['name']} {c['median_reprojection_error_px']:.2f} px"
            for c in manifest["cameras"]
            if c["median_reprojection_error_px"] is not None
        )
        check = f"\nMedian reprojection error of the demonstrator's keypoints when published: {errors}.\n"
    else:
        rows.append(("capture", f"`{manifest['path']}`"))
        what = "a 3D capture"
        check = ""
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return f"""---
{data.to_yaml()}
---

# {repo}

A human right-arm demonstration for `lerobot_xekbc` (the `xekbc` command): {what}.
Read into BODY25 keypoints in metres, Z up; `{MANIFEST_NAME}` says how (kind, paths, fps, offsets,
reader options).

| | |
|---|---|
{table}
{check}
## Load it

```bash
pip install lerobot_policy_xekbc  # the distribution of lerobot_xekbc and its xekbc command
xekbc demo-info hub:{repo}
xekbc retarget hub:{repo} --robot nao --out retargeted
xekbc build-dataset hub:{repo} --robot nao --out datasets
```

```python
from lerobot_xekbc.demonstration.hub import load_shared_demonstration

demo = load_shared_demonstration("hub:{repo}")
```

The files are fetched into the Hugging Face cache; once there, `HF_HUB_OFFLINE=1` loads them without
the network. Published with `xekbc push-demo` (lerobot_xekbc {manifest["lerobot_xekbc_version"]}).
"""


def push_demonstration(
    paths: Sequence[str | Path],
    repo_id: str,
    *,
    calibration: str | Path | None = None,
    fps: float | None = None,
    offsets: Sequence[int] | None = None,
    format: str | None = None,
    reader_options: dict | None = None,
    private: bool = False,
    force: bool = False,
    token: str | None = None,
    commit_message: str | None = None,
) -> PushedDemonstration:
    """Read the demonstration, stage its files with the manifest and card, and upload them as the
    dataset repo ``repo_id`` (created if new). A repo that holds other files than an earlier
    shared demonstration is refused unless ``force``; the upload replaces the repo's files."""
    repo_id_parts(repo_id, "--repo-id")
    with scratch_folder("xekbc-push-") as tmp:
        folder = tmp / "repo"
        folder.mkdir()
        manifest = stage_demonstration(
            paths,
            folder,
            repo_id,
            calibration=calibration,
            fps=fps,
            offsets=offsets,
            format=format,
            reader_options=reader_options,
        )
        files = tuple(sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()))
        api = HfApi(token=token)
        try:
            api.create_repo(repo_id, repo_type="dataset", private=private, exist_ok=True)
            existing = set(api.list_repo_files(repo_id, repo_type="dataset"))
            if not force and existing - {".gitattributes", "README.md"} and MANIFEST_NAME not in existing:
                raise HubDemoError(
                    f"{repo_id}: the dataset repo holds other files ({', '.join(sorted(existing)[:3])}, ...) "
                    "and no shared demonstration; choose another --repo-id or pass --force to replace them"
                )
            commit = api.upload_folder(
                repo_id=repo_id,
                repo_type="dataset",
                folder_path=folder,
                commit_message=commit_message
                or f"Demonstration ({manifest['kind']}, {manifest['frames']} frames)",
                delete_patterns=["*"],  # files of an earlier version that this one does not hold
            )
        except HubDemoError:
            raise
        except (HfHubHTTPError, OSError, ValueError) as err:
            raise HubDemoError(f"{repo_id}: the upload to the Hub failed ({_reason(err)})") from None
    url = getattr(commit, "commit_url", None) or f"https://huggingface.co/datasets/{repo_id}"
    return PushedDemonstration(repo_id, str(url), files, manifest)


def _reason(err: BaseException) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__


# --- fetching -----------------------------------------------------------------------------------


def fetch_demonstration(
    reference: str, *, cache_dir: str | Path | None = None, token: str | None = None
) -> SharedDemonstration:
    """Download (or find in the cache) ``hub:USER/NAME[@REVISION]`` and read its manifest."""
    repo_id, revision = parse_reference(reference)
    try:
        root = Path(
            snapshot_download(
                repo_id, repo_type="dataset", revision=revision, cache_dir=cache_dir, token=token
            )
        )
    except LocalEntryNotFoundError as err:
        cause = err.__cause__
        offline = "HF_HUB_OFFLINE" in str(err) or type(cause).__name__ == "OfflineModeIsEnabled"
        why = (
            "not in the Hugging Face cache and HF_HUB_OFFLINE is set; fetch it once with the network on"
            if offline
            else f"the Hub cannot be reached and it is not in the Hugging Face cache ({_reason(cause or err)})"
        )
        raise HubDemoError(f"{reference}: {why}") from None
    except RevisionNotFoundError:
        raise HubDemoError(f"{reference}: the dataset repo {repo_id} has no revision {revision!r}") from None
    except (RepositoryNotFoundError, GatedRepoError):
        raise HubDemoError(
            f"{reference}: no dataset repo {repo_id} on the Hub (or it is private or gated: log in with "
            "`hf auth login`)"
        ) from None
    except (HfHubHTTPError, OSError) as err:
        raise HubDemoError(f"{reference}: cannot fetch it from the Hub ({_reason(err)})") from None
    return read_shared(root, reference)


def read_shared(root: Path, reference: str) -> SharedDemonstration:
    """The shared demonstration in a repo's local copy ``root`` (its manifest checked against its files)."""
    repo_id, revision = parse_reference(reference)
    path = root / MANIFEST_NAME
    if not path.is_file():
        raise HubDemoError(
            f"{reference}: not a demonstration shared with xekbc push-demo (the repo has no {MANIFEST_NAME})"
        )
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise HubDemoError(f"{reference}: {MANIFEST_NAME} is not readable JSON ({_reason(err)})") from None
    where = f"{reference}: {MANIFEST_NAME}"
    if not isinstance(manifest, dict) or manifest.get("kind") not in ("capture", "cameras"):
        raise HubDemoError(f"{where}: 'kind' must be 'capture' or 'cameras'")
    if not isinstance(manifest.get("lerobot_xekbc_demonstration"), int) or (
        manifest["lerobot_xekbc_demonstration"] > MANIFEST_VERSION
    ):
        raise HubDemoError(
            f"{where}: manifest version {manifest.get('lerobot_xekbc_demonstration')!r}; this lerobot_xekbc "
            f"reads version {MANIFEST_VERSION} (upgrade lerobot_xekbc)"
        )

    def local(relpath: object, key: str) -> Path:
        if not isinstance(relpath, str):
            raise HubDemoError(f"{where}: '{key}' must be a path in the repo, not {relpath!r}")
        try:
            target = safe_child(root, relpath, f"'{key}'")
        except OutputPathError as err:
            raise HubDemoError(f"{where}: {err}") from None
        if not target.exists():
            raise HubDemoError(f"{where}: '{key}' names {relpath}, which the repo does not hold")
        return target

    fps = manifest.get("fps")
    if not isinstance(fps, (int, float)) or isinstance(fps, bool) or not fps > 0:
        raise HubDemoError(f"{where}: 'fps' must be a positive number, not {fps!r}")
    if manifest["kind"] == "capture":
        options = manifest.get("reader_options") or {}
        if not isinstance(options, dict) or set(options) - set(READER_OPTIONS):
            raise HubDemoError(f"{where}: 'reader_options' may hold only {', '.join(READER_OPTIONS)}")
        return SharedDemonstration(
            repo_id,
            revision,
            root,
            "capture",
            (local(manifest.get("path"), "path"),),
            None,
            None,
            float(fps),
            dict(options),
            manifest,
        )
    cameras = manifest.get("cameras")
    if not isinstance(cameras, list) or len(cameras) < 2 or not all(isinstance(c, dict) for c in cameras):
        raise HubDemoError(f"{where}: 'cameras' must list two or more cameras")
    offsets = manifest.get("offsets")
    if offsets is not None and (
        not isinstance(offsets, list)
        or len(offsets) != len(cameras)
        or not all(isinstance(o, int) and not isinstance(o, bool) for o in offsets)
    ):
        raise HubDemoError(f"{where}: 'offsets' must be null or one integer per camera")
    folders = tuple(local(c.get("folder"), "cameras[].folder") for c in cameras)
    return SharedDemonstration(
        repo_id,
        revision,
        root,
        "cameras",
        folders,
        local(manifest.get("calibration"), "calibration"),
        tuple(offsets) if offsets else None,
        float(fps),
        {"fps": float(fps)},
        manifest,
    )


def load_shared_demonstration(
    reference: str | SharedDemonstration,
    options: DemonstrationOptions | None = None,
    triangulation: TriangulationOptions | None = None,
) -> Demonstration:
    """A shared demonstration read and prepared as from its original files: a capture with the reader
    options it was published with (``options.reader_options`` override them), camera folders
    triangulated with its fps and offsets (``triangulation`` overrides the other options)."""
    options = options or DemonstrationOptions()
    shared = reference if isinstance(reference, SharedDemonstration) else fetch_demonstration(reference)
    if shared.kind == "capture":
        reader = {**shared.reader_options, **options.reader_options}
        return load_demonstration(shared.paths[0], replace(options, reader_options=reader))
    tri = triangulation or TriangulationOptions(fps=shared.fps, offsets=shared.offsets)
    capture = triangulate_views(shared.paths, shared.calibration, tri)
    return prepare(capture.sequence, options, " + ".join(str(p) for p in shared.paths))
