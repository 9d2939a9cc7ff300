"""Where and how commands write under ``--out``: name-derived paths checked to stay inside it, and
every output staged in a hidden sibling and moved into place only when complete.

Staging: ``<parent>/.<name>.partial-<token>/<name>``. Replacing an existing output renames it aside
(``<parent>/.<name>.old-<token>``), renames the new one in and only then deletes the old one, so a
crash at any step leaves the old or the new output whole. A run killed in the instant between the two
renames leaves the old one aside; the next run writing into the same folder puts it back and removes
every other leftover, with a one-line warning. Folders being written by a live process are locked
(``flock``) and left alone.
"""

from __future__ import annotations

import errno
import json
import os
import re
import secrets
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no liveness locks, leftovers are always stale
    fcntl = None

from lerobot_xekbc.errors import XekbcError

PLAIN_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")
LEFTOVER = re.compile(r"\.(?P<name>.+)\.(?P<kind>partial|old)-[0-9a-f]{8}")
# The steps of OutputSet.commit, in order; a hook is called with the step and the destination after each.
STEPS = ("staged", "moved-aside", "moved-in", "old-removed")

Hook = Callable[[str, Path], None]


class OutputPathError(XekbcError, ValueError):
    """A name, repo id or path would put an output outside ``--out``, or is not a plain name."""


class OutputCommitError(XekbcError):
    """Moving a run's outputs into place failed and could not be undone for all of them."""


class StaleOutputWarning(UserWarning):
    """Leftovers of an interrupted run were put back or removed."""


def plain_name(value: object, field: str) -> str:
    """``value`` if it is one plain file name: letters, digits, '-', '_', '.', not starting with '.'."""
    if not isinstance(value, str) or not PLAIN_NAME.fullmatch(value):
        raise OutputPathError(
            f"{field} {value!r} must be a plain name (letters, digits, '-', '_', '.', not starting with '.'), not a path"
        )
    return value


def repo_id_parts(repo_id: object, field: str = "repo id", origin: str = "") -> tuple[str, str]:
    """``(owner, name)`` of a repo id that is exactly ``owner/name`` with two plain names; ``origin``
    (e.g. "from the pattern '...'") is added to the error after the value."""
    parts = repo_id.split("/") if isinstance(repo_id, str) else []
    if len(parts) != 2 or not all(PLAIN_NAME.fullmatch(part) for part in parts):
        raise OutputPathError(
            f"{field} {repo_id!r}{f' ({origin})' if origin else ''} must look like 'owner/name', each a plain name "
            "(letters, digits, '-', '_', '.', not starting with '.')"
        )
    return parts[0], parts[1]


def safe_child(
    out: str | Path, relpath: str, field: str, *, parts: int | None = None, suffix: str = ""
) -> Path:
    """``out/relpath`` (+ ``suffix``) for a path made from a user-given name: every '/'-separated part
    must be a plain name (``parts`` of them when given) and the result must resolve inside ``out``."""
    pieces = relpath.split("/") if isinstance(relpath, str) else [relpath]
    if parts is not None and len(pieces) != parts:
        what = "a single name" if parts == 1 else f"{parts} names joined by '/'"
        raise OutputPathError(f"{field} {relpath!r} must be {what}, not a path")
    for piece in pieces:
        plain_name(piece, f"{field} {relpath!r}:" if len(pieces) > 1 else field)
    out = Path(out)
    path = out.joinpath(*pieces[:-1], pieces[-1] + suffix)
    if not path.resolve().is_relative_to(out.resolve()):
        raise OutputPathError(f"{field} {relpath!r}: {path} resolves outside {out}")
    return path


def output_folder(path: str | Path, option: str = "--out") -> Path:
    """``path`` as a folder to write into: refused when it, or its nearest existing ancestor, is not a folder."""
    path = Path(path)
    probe = path
    while not os.path.lexists(probe) and probe.parent != probe:
        probe = probe.parent
    if os.path.lexists(probe) and not probe.is_dir():
        reason = "exists and is not a folder" if probe == path else f"{probe} is not a folder"
        raise XekbcError(f"{option} {path}: {reason}")
    return path


def first_collision[T](pairs: Iterable[tuple[str, T]]) -> tuple[str, str, T] | None:
    """The first two sources mapped to the same target, as ``(first, second, target)``; None if all differ."""
    seen: dict[T, str] = {}
    for source, target in pairs:
        if target in seen:
            return seen[target], source, target
        seen[target] = source
    return None


# locks ---------------------------------------------------------------------------------------------
def _try_lock(path: str | Path) -> tuple[bool, int | None]:
    """``(free, fd)``: ``free`` is False when a live process holds ``path``'s lock; ``fd`` holds ours."""
    if fcntl is None:
        return True, None
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return True, None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
        os.close(fd)
        return error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN), None
    return True, fd


def _close(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)


def _remove(path: str | Path) -> None:
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    elif os.path.lexists(path):
        os.unlink(path)


def _sibling(destination: Path, kind: str) -> Path:
    return destination.with_name(f".{destination.name}.{kind}-{secrets.token_hex(4)}")


def clean_stale(parent: str | Path) -> list[str]:
    """Put back or remove what killed runs left in ``parent``: a moved-aside old output whose
    destination is missing is renamed back, every other leftover removed; one warning names them."""
    parent = Path(parent)
    try:
        entries = sorted(entry.name for entry in os.scandir(parent))
    except (FileNotFoundError, NotADirectoryError):
        return []
    restored, removed = [], []
    for name in entries:
        match = LEFTOVER.fullmatch(name)
        if not match:
            continue
        free, fd = _try_lock(parent / name)
        if not free:
            continue  # a live run is writing it
        try:
            destination = parent / match["name"]
            if match["kind"] == "old" and not os.path.lexists(destination):
                os.rename(parent / name, destination)
                restored.append(match["name"])
            else:
                _remove(parent / name)
                removed.append(name)
        finally:
            _close(fd)
    if restored or removed:
        done = ([f"put back {', '.join(restored)}"] if restored else []) + (
            [f"removed {', '.join(removed)}"] if removed else []
        )
        warnings.warn(
            f"{parent}: an earlier run was interrupted; {'; '.join(done)}", StaleOutputWarning, stacklevel=2
        )
    return restored + removed


# staging and replacing -------------------------------------------------------------------------------
@dataclass
class _Item:
    destination: Path
    staging: Path  # hidden folder holding the new output as staging / destination.name
    fd: int | None
    old: Path | None = None
    old_fd: int | None = None
    moved_in: bool = False

    @property
    def new(self) -> Path:
        return self.staging / self.destination.name


class OutputSet:
    """The outputs of one run: each written to the path ``stage`` returns, then all moved into place by
    ``commit`` (or on leaving the ``with`` block); an error before or during the moves changes nothing visible."""

    def __init__(self, hook: Hook | None = None) -> None:
        self._hook = hook
        self._items: list[_Item] = []
        self._created: list[Path] = []  # parent folders this set made, removed again if nothing is committed
        self.committed: list[Path] = []

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, kind: type | None, error: BaseException | None, traceback: object) -> None:
        if kind is None:
            try:
                self.commit()
            except BaseException:
                self.discard()
                raise
            return
        if isinstance(error, OSError) and self._items:
            error.filename = self._public_name(error.filename)
        self.discard()

    def _public_name(self, filename: object) -> object:
        """The destination a failed call on a staging path was writing (the last staged one if the
        error names no file), so that messages name the output, not its hidden staging folder."""
        if filename is None:
            return str(self._items[-1].destination)
        for item in self._items:
            for prefix in (str(item.new), str(item.staging)):
                if isinstance(filename, str) and (filename + os.sep).startswith(prefix + os.sep):
                    return (
                        str(item.destination) + filename[len(prefix) :]
                        if prefix == str(item.new)
                        else str(item.destination)
                    )
        return filename

    def _step(self, step: str, destination: Path) -> None:
        if self._hook is not None:
            self._hook(step, destination)

    def _make_parents(self, folder: Path) -> None:
        missing = []
        while not os.path.lexists(folder) and folder.parent != folder:
            missing.append(folder)
            folder = folder.parent
        for path in reversed(missing):
            path.mkdir()
            self._created.append(path)

    def stage(self, destination: str | Path) -> Path:
        """Where to write ``destination``'s new content (a file or a folder; the path does not exist yet)."""
        destination = Path(destination)
        if any(item.destination == destination for item in self._items):
            raise ValueError(f"{destination} is staged twice in one run")
        self._make_parents(destination.parent)
        clean_stale(destination.parent)
        staging = _sibling(destination, "partial")
        try:
            staging.mkdir()
        except OSError as error:
            error.filename = str(destination)
            raise
        self._items.append(_Item(destination, staging, _try_lock(staging)[1]))
        return self._items[-1].new

    def commit(self) -> list[Path]:
        """Move every staged output into place: each existing one aside, the new one in, and once all
        are in, the old ones deleted. On an error during the moves, every destination is put back."""
        if self.committed or not self._items:
            return self.committed
        for item in self._items:
            if not os.path.lexists(item.new):
                raise FileNotFoundError(errno.ENOENT, "nothing was written to the staged path", str(item.new))
            self._step("staged", item.destination)
        try:
            for item in self._items:
                if os.path.lexists(item.destination):
                    item.old_fd = _try_lock(item.destination)[1]
                    item.old = _sibling(item.destination, "old")
                    os.rename(item.destination, item.old)
                    self._step("moved-aside", item.destination)
                os.rename(item.new, item.destination)
                item.moved_in = True
                self._step("moved-in", item.destination)
        except BaseException:
            self._put_back()
            raise
        self.committed = [item.destination for item in self._items]
        self._created.clear()
        try:
            for item in self._items:
                if item.old is not None:
                    try:
                        _remove(item.old)
                    except OSError:
                        continue  # the new output is in; _release warns and the next run removes the old one
                    item.old = None
                    self._step("old-removed", item.destination)
        finally:
            self._release()
        return self.committed

    def _put_back(self) -> None:
        """Undo the moves done so far (newest first); raise naming the outputs that could not be undone."""
        stuck = []
        for item in reversed(self._items):
            try:
                if item.moved_in:
                    os.rename(item.destination, item.new)
                    item.moved_in = False
                if item.old is not None:
                    os.rename(item.old, item.destination)
                    item.old = None
            except OSError as error:
                stuck.append(f"{item.destination} ({error.strerror})")
        written = [str(item.destination) for item in self._items if item.moved_in]
        if stuck:
            raise OutputCommitError(
                f"could not put back {', '.join(stuck)}; new outputs in place: {', '.join(written) or 'none'}"
            )

    def discard(self) -> None:
        """Remove everything staged and not committed, and the parent folders this set created."""
        self._release()
        for folder in reversed(self._created):
            try:
                folder.rmdir()
            except OSError:
                break
        self._created.clear()

    def _release(self) -> None:
        """Remove the staging folders, and the old outputs once the new ones are in (an old output still
        aside after a failed put-back is kept: the next run puts it back)."""
        for item in self._items:
            for path in (item.staging, item.old if self.committed else None):
                if path is not None:
                    try:
                        _remove(path)
                    except OSError as error:
                        warnings.warn(
                            f"{path}: could not remove ({error.strerror}); the next run will",
                            StaleOutputWarning,
                            stacklevel=3,
                        )
            _close(item.fd)
            _close(item.old_fd)
            item.fd = item.old_fd = None
        if not self.committed:
            self._items = []


@contextmanager
def atomic_output(destination: str | Path, hook: Hook | None = None) -> Iterator[Path]:
    """A staging path for one file or folder, moved to ``destination`` only if the block completes."""
    with OutputSet(hook) as outputs:
        yield outputs.stage(destination)


def write_text(path: str | Path, text: str) -> Path:
    """``text`` (UTF-8) at ``path``, whole or not at all."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | Path, data: object) -> Path:
    """``data`` as indented JSON at ``path``, whole or not at all."""
    return write_text(path, json.dumps(data, indent=2) + "\n")


def write_with(path: str | Path, writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp)`` on a staging path with ``path``'s name and move the result to ``path``."""
    with atomic_output(path) as tmp:
        writer(tmp)
    return Path(path)


@contextmanager
def scratch_folder(prefix: str) -> Iterator[Path]:
    """A private folder for files that are only staged on their way elsewhere (an upload), removed
    afterwards whatever happens; never a place a result is written to."""
    with tempfile.TemporaryDirectory(prefix=prefix) as folder:
        yield Path(folder)
