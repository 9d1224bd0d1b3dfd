"""What a ``workbench design`` run has finished, kept so that a killed run resumes.

Every batch of the design (the search's candidates, the certificates, the robustness checks,
the sub-box certificates of the box cover) goes through :func:`run_tasks`. While a
:class:`Journal` is active (:func:`active`), each finished task's result is appended to the
journal file as one line as soon as it arrives, and a task whose line is already there is not
run again. The search is deterministic (a seeded differential evolution fed the same scores),
so a run started again after a kill asks for the same tasks in the same order and takes the
finished ones from the journal.

A line is ``{"key", "sha256", "value"}``: ``key`` digests the task function's name, the
study's hash and every other part of the task, and the code version
(:func:`workbench.results.store.code_version`), so a changed study or workbench never reuses
a result; ``value`` is the pickled result (exact floats) and ``sha256`` its digest. A line
cut short by a kill, or damaged, does not parse or does not match its digest and is ignored.
The journal lives beside the output study (``.NAME.toml.journal``) and is removed when the
design has written its files. A journal that cannot be written (a full disk) is given up with
one warning, and the design goes on without it.
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import hashlib
import json
import os
import pickle
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchWarning
from workbench.runtime import executors

_ACTIVE: list[Journal] = []


def journal_path(out: Path) -> Path:
    """The journal of a design writing *out*."""
    return out.with_name(f".{out.name}.journal")


def _plain(value: Any) -> Any:
    from workbench.study.model import Study

    if isinstance(value, Study):
        return {"study": value.hash}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, Fraction):
        return f"{value.numerator}/{value.denominator}"
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return repr(value)


class Journal:
    """The finished tasks of one design run, read from and appended to *path*."""

    def __init__(self, path: Path, code: str) -> None:
        self.path = path
        self.code = code
        self.done: dict[str, Any] = {}
        self.reused = 0
        self.broken = False
        try:
            lines = path.read_bytes().splitlines()
        except OSError:
            lines = []
        for line in lines:
            try:
                entry = json.loads(line)
                raw = base64.b64decode(entry["value"], validate=True)
                if hashlib.sha256(raw).hexdigest() != entry["sha256"]:
                    continue
                self.done[entry["key"]] = pickle.loads(raw)  # noqa: S301 - written by us
            except Exception:  # noqa: BLE001 - a cut or damaged line is skipped
                continue

    def key(self, fn: Callable[[Any], Any], task: Any) -> str:
        name = f"{getattr(fn, '__module__', '')}.{getattr(fn, '__qualname__', repr(fn))}"
        text = json.dumps([name, self.code, _plain(task)], sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def record(self, key: str, value: Any) -> None:
        """Append one finished task (given up, with one warning, when the file cannot grow)."""
        self.done[key] = value
        if self.broken:
            return
        raw = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        line = json.dumps(
            {
                "key": key,
                "sha256": hashlib.sha256(raw).hexdigest(),
                "value": base64.b64encode(raw).decode("ascii"),
            }
        )
        try:
            with open(self.path, "ab") as handle:
                handle.write(line.encode("ascii") + b"\n")
                handle.flush()
                os.fsync(handle.fileno())
        except OSError as exc:
            self.broken = True
            warnings.warn(
                f"design journal {self.path} cannot be written ({exc.strerror or exc}); "
                "going on without it (a killed run would start over)",
                WorkbenchWarning,
                stacklevel=2,
            )

    def remove(self) -> None:
        with contextlib.suppress(OSError):
            self.path.unlink()


@contextlib.contextmanager
def active(path: Path, *, quiet: bool = False) -> Iterator[Journal]:
    """Keep a journal at *path* for the batches run inside; it is left in place on an error
    or a kill (the next run resumes from it) and removed by the caller once the files are
    written (:meth:`Journal.remove`)."""
    from workbench.results.store import code_version

    journal = Journal(path, code_version())
    if journal.done and not quiet:
        print(
            f"[design] resuming: {len(journal.done)} finished tasks in {path}",
            file=sys.stderr,
            flush=True,
        )
    _ACTIVE.append(journal)
    try:
        yield journal
    finally:
        _ACTIVE.remove(journal)


def run_tasks(fn: Callable[[Any], Any], tasks: Sequence[Any], **options: Any) -> Any:
    """:func:`workbench.runtime.executors.run_tasks`, taking the tasks the active journal has
    finished from it and recording the others as they finish (no journal: the same call)."""
    if not _ACTIVE:
        return executors.run_tasks(fn, tasks, **options)
    journal = _ACTIVE[-1]
    keys = [journal.key(fn, t) for t in tasks]
    todo = [i for i, k in enumerate(keys) if k not in journal.done]
    journal.reused += len(tasks) - len(todo)
    given = options.pop("on_result", None)

    def finished(index: int, value: Any) -> None:
        journal.record(keys[todo[index]], value)
        if given is not None:
            given(todo[index], value)

    batch = executors.run_tasks(fn, [tasks[i] for i in todo], on_result=finished, **options)
    return dataclasses.replace(  # the batch's own flags (interrupted, lost) kept
        batch,
        results=tuple(journal.done.get(k) for k in keys),
        done=tuple(k in journal.done for k in keys),
    )
