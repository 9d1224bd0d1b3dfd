"""A killed ``workbench run`` (SIGKILL) leaves no worker behind, and the next run is clean.

The workers of a run, and the pool processes a step starts in turn, die with their parent:
nothing keeps computing, holds the run's lock or writes a result after the parent is gone,
and the next run neither waits for the lock nor reports the unfinished steps as corrupt.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import psutil
import pytest

from workbench.pipeline.run import run
from workbench.pipeline.runner import Step
from workbench.results.record import Result
from workbench.study.model import load_study

# Run in a child process: two steps in forked workers, one of which starts a process pool.
SCRIPT = r"""
import os, sys, time
from pathlib import Path
from workbench.runtime.executors import run_tasks
from workbench.pipeline.run import run
from workbench.pipeline.runner import Step
from workbench.results.record import Result
from workbench.study.model import load_study

marker = Path(sys.argv[1])

def nap(i):
    time.sleep(60)
    (marker / f"late-task-{i}").write_text("written after the run was killed")
    return i

def slow(*, study):
    time.sleep(60)
    (marker / "late-step").write_text("written after the run was killed")
    return Result.create("slow", {})

def nested(*, study):
    run_tasks(nap, [1, 2], workers=2, quiet=True)
    return Result.create("nested", {})

study = load_study()
steps = [Step("slow", "slow", "x", (slow,), study), Step("nested", "nested", "x", (nested,), study)]
run(study, out=marker / "reports", steps=steps, quiet=True, workers=2, no_pdf=True)
"""


def _wait_for_descendants(proc: psutil.Process, count: int, timeout: float) -> list:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        children = proc.children(recursive=True)
        if len(children) >= count:
            return children
        time.sleep(0.1)
    raise AssertionError(f"expected {count} worker processes, saw {proc.children(recursive=True)}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork and /proc")
def test_no_worker_survives_a_killed_run(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    parent = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(tmp_path)], env=env, stderr=subprocess.PIPE
    )
    workers: list = []
    try:
        # two step workers, and the two pool processes of the nested step
        workers = _wait_for_descendants(psutil.Process(parent.pid), 4, timeout=60)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        _, alive = psutil.wait_procs(workers, timeout=5)
        assert alive == [], f"workers outlived their parent: {alive}"
    finally:
        parent.kill()
        parent.wait()
        for worker in workers:  # only if the test failed: leave nothing running
            with contextlib.suppress(psutil.Error):
                worker.kill()
    assert not any(p.name.startswith("late") for p in tmp_path.iterdir())
    # the next run gets the lock at once, and an unfinished step is recomputed without a warning
    study = load_study()

    def quick(*, study: object) -> Result:
        return Result.create("quick", {"value": 1.0})

    steps = [Step(name, name, "x", (quick,), study) for name in ("slow", "nested")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a "corrupt" warning would fail the test
        again = run(study, out=tmp_path / "reports", steps=steps, quiet=True, no_pdf=True)
    assert [s["status"] for s in again.data["steps"]] == ["computed", "computed"]
    leftovers = [p.name for p in (tmp_path / "reports" / "paper" / "results").iterdir()]
    assert sorted(leftovers) == ["manifest.json", "nested", "run.lock", "slow"]


# A dask LocalCluster in a child process, both of its workers inside a task that writes a file
# once it starts and another one after a minute.
DASK_SCRIPT = r"""
import sys, time
from pathlib import Path
from workbench.runtime.executors import run_tasks

marker = Path(sys.argv[1])

def nap(i):
    (marker / f"started-{i}").write_text("")
    time.sleep(60)
    (marker / f"late-task-{i}").write_text("written after the parent was killed")
    return i

if __name__ == "__main__":
    run_tasks(nap, [1, 2], executor="dask", workers=2, quiet=True)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc")
def test_no_dask_worker_survives_a_killed_parent(tmp_path: Path) -> None:
    """distributed's worker processes hold a pipe from the parent and exit when it closes."""
    pytest.importorskip("distributed")
    script = tmp_path / "dask_parent.py"  # a file: dask's spawned workers import the task's module
    script.write_text(DASK_SCRIPT)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    parent = subprocess.Popen(
        [sys.executable, str(script), str(tmp_path)],
        env=env,
        stderr=subprocess.DEVNULL,
        cwd=tmp_path,
    )
    workers: list = []
    try:
        deadline = time.monotonic() + 60
        while not all((tmp_path / f"started-{i}").exists() for i in (1, 2)):
            assert time.monotonic() < deadline, "the dask tasks never started"
            assert parent.poll() is None, "the dask parent ended early"
            time.sleep(0.1)
        workers = psutil.Process(parent.pid).children(recursive=True)
        assert len(workers) >= 2  # two workers (and multiprocessing's resource tracker)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        _, alive = psutil.wait_procs(workers, timeout=10)
        assert alive == [], f"dask workers outlived their parent: {alive}"
    finally:
        parent.kill()
        parent.wait()
        for worker in workers:  # only if the test failed: leave nothing running
            with contextlib.suppress(psutil.Error):
                worker.kill()
    assert not any(p.name.startswith("late") for p in tmp_path.iterdir())
