"""The JIT cache folder: where libraries live, their locks, records and size cap.

``$WORKBENCH_CACHE/jit`` (default ``~/.cache/beam-workbench/jit``, :func:`cache_dir`). After each
new library is written, :func:`prune` deletes the least recently used libraries (a cache hit
refreshes a library's time) until the folder holds at most ``$WORKBENCH_CACHE_MAX_MB`` megabytes
(default :data:`DEFAULT_CAP_MB`); a library used or written in the last :data:`IN_USE_S` seconds
is never deleted. Lookups and pruning take a shared and an exclusive lock on ``jit/.lock``
(:func:`lock`), so that a library is not deleted between being found and being loaded, and a
miss is compiled under an exclusive lock of its own key (:func:`building`, ``jit/.locks/<key>``):
processes that miss the same library at once compile it once. Each library's digest record
lives beside it (:func:`record_path`). What is compiled, and how a library is verified and
loaded, is :mod:`workbench.sim.jit.compile`.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path

from workbench.errors import ParameterError
from workbench.runtime.lru import evict_least_recent

__all__ = [
    "CAP_ENV",
    "DEFAULT_CAP_MB",
    "IN_USE_S",
    "LOCKS",
    "LOCK_KEPT_S",
    "building",
    "cache_cap_bytes",
    "cache_dir",
    "discard",
    "file_sha256",
    "lock",
    "prune",
    "record_path",
]

CAP_ENV = "WORKBENCH_CACHE_MAX_MB"
DEFAULT_CAP_MB = 500.0
IN_USE_S = 120.0
#: A build lock (:func:`building`) older than this is deleted by :func:`prune` (at worst two
#: processes then compile one library side by side, as without the lock).
LOCK_KEPT_S = 86400.0
#: The folder of the per-key build locks of :func:`building` (inside the cache folder).
LOCKS = ".locks"


def cache_dir() -> Path:
    """``$WORKBENCH_CACHE/jit`` or ``~/.cache/beam-workbench/jit`` (created on demand)."""
    root = os.environ.get("WORKBENCH_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "beam-workbench"
    return base / "jit"


def cache_cap_bytes() -> int:
    """The cache's size cap: ``$WORKBENCH_CACHE_MAX_MB`` megabytes, else :data:`DEFAULT_CAP_MB`."""
    raw = os.environ.get(CAP_ENV, "").strip()
    if not raw:
        return int(DEFAULT_CAP_MB * 1e6)
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not (value >= 0 and value != float("inf")):
        raise ParameterError(f"{CAP_ENV} must be a number of megabytes >= 0, got {raw!r}")
    return int(value * 1e6)


@contextlib.contextmanager
def lock(folder: Path, *, exclusive: bool) -> Iterator[None]:
    """Hold ``folder/.lock`` shared (lookups, loads) or exclusive (publishing, pruning).

    A folder where the lock file cannot be made (read-only) is used without it: nothing with
    this process's permissions writes there. Raises OSError when *folder* cannot be created.
    """
    folder.mkdir(parents=True, exist_ok=True)
    with _held(folder / ".lock", exclusive=exclusive):
        yield


@contextlib.contextmanager
def _held(path: Path, *, exclusive: bool) -> Iterator[None]:
    """Hold an flock on the file *path* (made if missing), or nothing where it cannot be made
    (a read-only folder)."""
    try:
        handle = open(path, "a+")  # noqa: SIM115 (closed below)
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@contextlib.contextmanager
def building(folder: Path, key: str) -> Iterator[None]:
    """Hold ``folder/.locks/<key>`` exclusively while the library of *key* is built.

    Processes that miss the same library at once (a run's steps share their loops) then compile
    it once: the others wait and find it in the folder. Other keys build side by side. A folder
    where the lock cannot be made (read-only) is used without it.
    """
    with contextlib.suppress(OSError):
        (folder / LOCKS).mkdir(parents=True, exist_ok=True)
    with _held(folder / LOCKS / key, exclusive=True):
        yield


def record_path(library: Path) -> Path:
    """Where the digest record of *library* lives (beside it)."""
    return library.with_name(library.name + ".sha256")


def file_sha256(path: Path) -> str:
    """The SHA-256 of the file *path*, hex (read in 1 MB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def discard(library: Path) -> None:
    """Delete a library that failed its check, and its record (where the folder allows)."""
    with contextlib.suppress(OSError), lock(library.parent, exclusive=True):
        library.unlink(missing_ok=True)
        record_path(library).unlink(missing_ok=True)


def prune(folder: Path | None = None, *, cap_bytes: int | None = None) -> list[Path]:
    """Delete the least recently used libraries until *folder* fits *cap_bytes*.

    Index entries (:mod:`workbench.sim.jit.index`) whose library is gone are deleted too.

    Parameters
    ----------
    folder
        The cache folder (default :func:`cache_dir`).
    cap_bytes
        The cap (default :func:`cache_cap_bytes`).

    Returns
    -------
    list of Path
        The libraries deleted, oldest first. Libraries used or written in the last
        :data:`IN_USE_S` seconds are kept even when the folder stays above the cap.
    """
    folder = cache_dir() if folder is None else folder
    cap = cache_cap_bytes() if cap_bytes is None else cap_bytes
    if not folder.is_dir():
        return []
    with lock(folder, exclusive=True):
        removed = evict_least_recent(
            folder.glob("*.so"),
            cap,
            keep_since=time.time() - IN_USE_S,
            also=lambda lib: record_path(lib).unlink(missing_ok=True),
        )
        for stale in (folder / LOCKS).glob("*"):  # build locks of keys not built for a day
            with contextlib.suppress(OSError):
                if stale.stat().st_mtime < time.time() - LOCK_KEPT_S:
                    stale.unlink()
        for index in folder.glob("*.key"):  # entries of workbench.sim.jit.index
            with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
                if not (folder / str(json.loads(index.read_text())["library"])).is_file():
                    index.unlink()
    return removed
