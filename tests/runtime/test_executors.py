"""Executors: results in task order, agreement between local and dask, interruption, bad input."""

from __future__ import annotations

import math
import time

import pytest

from workbench.errors import ParameterError
from workbench.runtime.executors import Batch, check_executor, run_tasks

TASKS = [0.5 * k for k in range(7)]
EXPECTED = tuple(math.sqrt(t) for t in TASKS)  # independent: computed in this process

try:
    import distributed  # noqa: F401

    HAVE_DASK = True
except ImportError:
    HAVE_DASK = False

needs_dask = pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not installed")


def test_local_processes_return_results_in_task_order() -> None:
    batch = run_tasks(math.sqrt, TASKS, quiet=True)
    assert isinstance(batch, Batch)
    assert batch.results == EXPECTED
    assert batch.complete and not batch.interrupted
    assert (batch.executor, batch.workers) == ("local", 2)


def test_no_tasks_is_an_empty_complete_batch() -> None:
    batch = run_tasks(math.sqrt, [], quiet=True)
    assert batch.results == () and batch.complete


def test_progress_goes_to_stderr(capsys) -> None:
    run_tasks(math.sqrt, TASKS[:3], label="demo")
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "[demo 3/3]" in captured.err


def test_a_task_error_propagates() -> None:
    with pytest.raises(ValueError, match="math domain error"):
        run_tasks(math.sqrt, [1.0, -1.0, 4.0], quiet=True)


def test_interruption_keeps_completed_results() -> None:
    seen: list[int] = []

    def interrupt_after_two(index: int, value: float) -> None:
        seen.append(index)
        if len(seen) == 2:
            raise KeyboardInterrupt

    batch = run_tasks(math.sqrt, TASKS, on_result=interrupt_after_two, quiet=True)
    assert batch.interrupted and not batch.complete
    assert sum(batch.done) == 2
    for index, (done, value) in enumerate(zip(batch.done, batch.results, strict=True)):
        assert (value == EXPECTED[index]) if done else (value is None)


@needs_dask
def test_dask_local_cluster_agrees_with_local_processes() -> None:
    local = run_tasks(math.sqrt, TASKS, quiet=True)
    dask = run_tasks(math.sqrt, TASKS, executor="dask", quiet=True)
    assert dask.results == local.results == EXPECTED
    assert dask.executor == "dask" and dask.complete


@needs_dask
def test_dask_on_an_existing_scheduler() -> None:
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        batch = run_tasks(
            math.sqrt, TASKS[:3], executor="dask", scheduler=cluster.scheduler_address, quiet=True
        )
    assert batch.results == EXPECTED[:3]


@needs_dask
@pytest.mark.parametrize("address", ["tcp://127.0.0.1:9", "not-an-address"])
def test_unreachable_scheduler_is_a_prompt_parameter_error(address) -> None:
    start = time.monotonic()
    with pytest.raises(ParameterError, match="--scheduler must be the address of a reachable"):
        run_tasks(math.sqrt, [1.0], executor="dask", scheduler=address, quiet=True)
    assert time.monotonic() - start < 30  # a hang guard, not a timing test


@pytest.mark.parametrize(
    ("executor", "scheduler", "workers", "message"),
    [
        ("threads", None, None, "--executor must be one of local, dask, got 'threads'"),
        ("local", "tcp://x:1", None, "--scheduler needs --executor dask"),
        ("local", None, 0, "--workers must be an integer >= 1, got 0"),
        ("local", None, 1.5, "--workers must be an integer >= 1, got 1.5"),
    ],
)
def test_bad_executor_options(executor, scheduler, workers, message) -> None:
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        check_executor(executor, scheduler, workers)
