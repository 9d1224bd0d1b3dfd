"""Session fixtures' helpers: a folder every pytest-xdist worker of one session sees, and a
file lock, so that an expensive computation that several test files read is done once per
session (the first worker to ask computes it under the lock, the others wait and read it; the
pattern of pytest-xdist's documentation). Without xdist the session's own folder is used."""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

import pytest


def shared_folder(tmp_path_factory: pytest.TempPathFactory, name: str) -> Path:
    """The folder *name* that every worker of this session sees."""
    base = tmp_path_factory.getbasetemp()
    worker = os.environ.get("PYTEST_XDIST_WORKER")  # set in xdist's workers (gw0, gw1, ...)
    folder = (base if worker is None else base.parent) / name
    folder.mkdir(exist_ok=True)
    return folder


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on *path* (created if missing) for the block."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
