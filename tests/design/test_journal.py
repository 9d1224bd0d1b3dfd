"""A killed ``workbench design`` resumes its finished tasks from the journal, never writes a
half study file, and a full disk leaves the previous files intact."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from workbench.design import journal
from workbench.design import retune as retune_mod
from workbench.errors import ParameterError, WorkbenchWarning
from workbench.results import record
from workbench.results.record import Result
from workbench.study.model import study_from_dict

from .shared_design import Designed, design_cmd, design_env
from .test_design import tiny_raw

COUNTS = "WB_TEST_JOURNAL_COUNTS"


def square(x: int) -> int:
    """A task that leaves a trace of every time it really runs."""
    with open(os.environ[COUNTS], "a") as handle:
        handle.write(f"{x}\n")
    return x * x


def runs(path: Path) -> list[int]:
    return sorted(int(v) for v in path.read_text().split()) if path.exists() else []


def test_finished_tasks_are_taken_from_the_journal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    counts = tmp_path / "counts"
    monkeypatch.setenv(COUNTS, str(counts))
    path = tmp_path / ".x.toml.journal"
    with journal.active(path, quiet=True):
        first = journal.run_tasks(square, [1, 2, 3], workers=2, quiet=True)
    assert first.results == (1, 4, 9) and first.complete
    assert runs(counts) == [1, 2, 3]
    with journal.active(path, quiet=True) as again:  # a new run: reads what is there
        second = journal.run_tasks(square, [1, 2, 3, 4], workers=2, quiet=True)
    assert second.results == (1, 4, 9, 16) and again.reused == 3
    assert runs(counts) == [1, 2, 3, 4]  # only the new task ran
    # a line cut short by a kill, and a damaged one, are ignored
    lines = path.read_bytes().splitlines()
    entry = json.loads(lines[0])
    entry["sha256"] = "0" * 64
    path.write_bytes(b"\n".join([json.dumps(entry).encode(), *lines[1:], lines[-1][:40]]))
    kept = journal.Journal(path, again.code)
    assert len(kept.done) == 3
    other = journal.Journal(path, "other code")  # another code version: a different key
    assert all(other.key(square, i) != kept.key(square, i) for i in (1, 2))


def test_without_a_journal_nothing_is_recorded(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv(COUNTS, str(tmp_path / "counts"))
    assert journal.run_tasks(square, [5], workers=1, quiet=True).results == (25,)
    assert list(tmp_path.glob(".*journal")) == []


def test_a_journal_on_a_full_disk_is_given_up_with_one_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(COUNTS, str(tmp_path / "counts"))
    real_open = open

    def full(file: Any, mode: str = "r", *a: Any, **k: Any) -> Any:
        if str(file).endswith(".journal") and "a" in mode:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(file, mode, *a, **k)

    monkeypatch.setattr("builtins.open", full)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with journal.active(tmp_path / ".y.toml.journal", quiet=True) as j:
            got = journal.run_tasks(square, [1, 2, 3], workers=1, quiet=True)
    assert got.results == (1, 4, 9) and j.broken
    msgs = [w for w in caught if issubclass(w.category, WorkbenchWarning)]
    assert len(msgs) == 1 and "cannot be written" in str(msgs[0].message)


def _fake_design(study: Any, out: Path, **_: Any) -> tuple[Result, str]:
    data = {"redesign_hash": "new", "study_file": str(out)}
    return Result.create("design", data, study_name=study.name), "# new study\n"


def test_full_disk_while_writing_leaves_the_previous_pair(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    study = study_from_dict(tiny_raw())
    out = tmp_path / "tiny-redesign.toml"
    old_json = json.dumps({"redesign_hash": "old", "provenance": {}}).encode()
    out.write_bytes(b"# the previous study\n")
    out.with_suffix(".json").write_bytes(old_json)
    monkeypatch.setattr(retune_mod, "_designed", _fake_design)
    real = record.os.fdopen
    opened: list[int] = []

    def fdopen(fd: int, *a: Any, **k: Any) -> Any:
        opened.append(fd)
        if len(opened) == 2:  # the second file of the pair: the disk is full
            os.close(fd)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, *a, **k)

    monkeypatch.setattr(record.os, "fdopen", fdopen)
    with pytest.raises(ParameterError, match="free space") as err:
        retune_mod.retune(study=study, out=out)
    assert "\n" not in str(err.value)
    assert out.read_bytes() == b"# the previous study\n"
    assert out.with_suffix(".json").read_bytes() == old_json
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "tiny-redesign.json",
        "tiny-redesign.toml",
    ]
    monkeypatch.setattr(record.os, "fdopen", real)
    retune_mod.retune(study=study, out=out)  # with space again: both new, no journal left
    assert out.read_text() == "# new study\n"
    assert json.loads(out.with_suffix(".json").read_text())["redesign_hash"] == "new"
    assert not journal.journal_path(out).exists()


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="process groups")
def test_a_killed_design_resumes_and_ends_as_an_uninterrupted_one(
    tmp_path: Path, tiny_study_file: Path, uninterrupted_design: Callable[[], Designed]
) -> None:
    """Killed, resumed, then compared with an uninterrupted design of the same study that other
    processes computed (shared with the re-certification of the Pareto points, conftest.py)."""
    env = design_env()
    out = tmp_path / "killed" / "tiny-redesign.toml"
    out.parent.mkdir()
    proc = subprocess.Popen(
        design_cmd(tiny_study_file, out), env=env, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    killed = False
    assert proc.stderr is not None
    for line in proc.stderr:  # kill on an event: the first certificate finished
        if line.startswith("[design certificates") and " done" in line:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
    proc.wait(timeout=30)
    assert killed and proc.returncode == -signal.SIGKILL
    assert not out.exists() and not out.with_suffix(".json").exists()  # no half study
    assert journal.journal_path(out).exists()
    resumed = subprocess.run(
        design_cmd(tiny_study_file, out), env=env, capture_output=True, text=True, timeout=1200
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    line = next(x for x in resumed.stderr.splitlines() if x.startswith("[design] resuming:"))
    assert int(line.split()[2]) >= 6  # the five candidates of the search and a certificate
    assert not journal.journal_path(out).exists()
    fresh = uninterrupted_design()  # asked for last: the other worker computes it meanwhile
    assert fresh.out.parent != out.parent and not journal.journal_path(fresh.out).exists()
    a = json.loads(out.with_suffix(".json").read_text())
    b = fresh.doc
    for key in ("chosen", "pareto", "paper", "ranking"):
        assert a[key] == b[key]  # the same numbers, bit for bit, on the same machine
    assert a["robust"]["bound"]["bound"] == b["robust"]["bound"]["bound"]
    assert tomllib.loads(out.read_text()) == tomllib.loads(fresh.out.read_text())
