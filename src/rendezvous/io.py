"""Atomic file writes and output folders.

A result file is either complete or absent, never half written
(:func:`atomic_write_bytes` and friends).  An output folder holds one kind of output (a
run, a sweep, a comparison): :func:`check_output_dir` refuses a folder that holds another
kind, and :func:`staged_output_dir` builds a run's folder beside its place and moves it in
only when complete, so an interrupted run leaves nothing half written behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .errors import RendezvousError

__all__ = ["publish", "atomic_write_bytes", "atomic_write_text", "atomic_write_json", "atomic_savez",
           "OUTPUT_KINDS", "output_kind", "check_output_dir", "staged_output_dir"]

# The files that mark each kind of output folder (also in folders older than this check).
OUTPUT_KINDS = {
    "run": ("run.json", "result.npz"),
    "sweep": ("sweep.json", "trials"),
    "compare": ("comparison.json", "runs.csv"),
}
_ARTICLE = {"run": "a run", "sweep": "a sweep", "compare": "a comparison"}
MANIFEST = "rendezvous.json"  # {"kind": ..., "files": [...]} written by staged_output_dir
_STAGING = ".partial-"  # prefix part of a folder being written (see staged_output_dir)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish(tmp: str, path: Path) -> None:
    """Give a finished temporary file the usual permissions and move it into place."""
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates files readable by the owner only
    os.replace(tmp, path)


def _atomic(path: Path, write) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    _atomic(path, lambda fh: fh.write(data))


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def atomic_savez(path, **arrays) -> None:
    _atomic(path, lambda fh: np.savez_compressed(fh, **arrays))


# ------------------------------------------------------------------ output folders --
def output_kind(path) -> str | None:
    """The kind of output a folder holds (``"run"``, ``"sweep"``, ``"compare"``), by the
    files it holds; ``None`` for a missing, empty or foreign folder.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> output_kind(d) is None
    True
    >>> _ = (d / "sweep.json").write_text("{}")
    >>> output_kind(d)
    'sweep'
    """
    p = Path(path)
    if not p.is_dir():
        return None
    manifest = _read_manifest(p)
    if manifest.get("kind") in OUTPUT_KINDS:
        return manifest["kind"]
    for kind, markers in OUTPUT_KINDS.items():
        if any((p / m).exists() for m in markers):
            return kind
    return None


def _read_manifest(folder: Path) -> dict:
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def check_output_dir(path, kind: str, *, create: bool = True) -> Path:
    """Make sure ``path`` can take output of ``kind``, before any work is done.

    Refuses (:class:`~rendezvous.errors.RendezvousError`, one line) a path that is a file
    or a folder holding another kind of output; a folder of the same kind is rewritten
    (a run) or resumed (a sweep).  With ``create`` the folder is made.
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"unknown output kind {kind!r}")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise RendezvousError(f"--out {p} is a file, not a folder")
    found = output_kind(p)
    if found is not None and found != kind:
        marker = next((m for m in OUTPUT_KINDS[found] if (p / m).exists()), MANIFEST)
        raise RendezvousError(
            f"--out {p} holds {_ARTICLE[found]}'s output ({marker}); writing "
            f"{_ARTICLE[kind]}'s files there would mix or replace them: choose another folder"
        )
    if create:
        p.mkdir(parents=True, exist_ok=True)
    return p


@contextlib.contextmanager
def staged_output_dir(path, kind: str = "run"):
    """A temporary sibling folder to write ``kind`` output into, moved to ``path`` at the end.

    The check of :func:`check_output_dir` is made first (and the sibling is created, so a
    folder that cannot be written fails before any work).  When the block ends normally
    a manifest ``rendezvous.json`` (the kind and the files) is added and the files are
    moved into ``path`` (the folder itself is renamed into place when ``path`` does not
    exist yet or is empty); files a previous output of the same kind listed in its
    manifest and this one does not write are removed (a stale figure), other files are
    left alone.  When the block raises, including on Ctrl-C, the sibling is removed and
    ``path`` is left as it was.  A hard kill leaves only a hidden
    ``.NAME.partial-*`` folder, which says by its name that it is incomplete.
    """
    p = Path(path)
    check_output_dir(p, kind, create=False)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{p.name}{_STAGING}", dir=p.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private to the owner
        files = sorted(e.name for e in tmp.iterdir())
        atomic_write_json(tmp / MANIFEST, {"kind": kind, "files": files})
        if p.is_dir() and not any(p.iterdir()):
            p.rmdir()
        if not p.exists():
            os.replace(tmp, p)
        else:
            old = _read_manifest(p)
            if old.get("kind") == kind:
                for name in set(old.get("files") or ()) - set(files) - {MANIFEST}:
                    stale = p / Path(str(name)).name
                    if stale.is_file():
                        stale.unlink()
            for entry in sorted(tmp.iterdir()):
                target = p / entry.name
                if target.is_dir() and not entry.is_dir():
                    raise RendezvousError(f"--out {p}: {target} is a folder, not a file")
                if entry.is_dir() and target.exists():
                    shutil.rmtree(target)
                os.replace(entry, target)
            tmp.rmdir()
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
