"""The solver threads of a process: the default, the variable (a malformed one refused by the
CLI before any work), and one per worker."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from workbench.errors import ParameterError
from workbench.runtime.executors import run_tasks
from workbench.runtime.threads import DEFAULT_MAX, VARIABLE, one_per_worker, solver_threads


def _threads_here(_task: int) -> str | None:
    return os.environ.get(VARIABLE)


def test_the_default_is_the_cores_at_most_two_and_the_variable_overrides_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv(VARIABLE, raising=False)
    assert solver_threads() == max(1, min(DEFAULT_MAX, len(os.sched_getaffinity(0))))
    monkeypatch.setenv(VARIABLE, "3")
    assert solver_threads() == 3
    for bad in ("0", "-1", "two", "1.5"):
        monkeypatch.setenv(VARIABLE, bad)
        with pytest.raises(ParameterError, match=f"{VARIABLE} must be a whole number.*{bad!r}"):
            solver_threads()
    one_per_worker()
    assert solver_threads() == 1


def test_workers_that_share_the_cores_solve_on_one_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(VARIABLE, "2")
    batch = run_tasks(_threads_here, [0, 1, 2], workers=2, quiet=True)
    assert batch.results == ("1", "1", "1")
    alone = run_tasks(_threads_here, [0], workers=2, quiet=True)  # one task: one worker
    assert alone.results == ("2",)
    assert os.environ[VARIABLE] == "2"  # the parent keeps its own


def test_a_malformed_variable_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from workbench.commands.cli import main

    monkeypatch.setenv(VARIABLE, "many")
    monkeypatch.chdir(tmp_path)
    assert main(["modes"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"workbench: error: {VARIABLE} must be a whole number of threads >= 1, got 'many'"
    )
    assert not any(tmp_path.iterdir())  # nothing written
