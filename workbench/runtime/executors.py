"""Run independent tasks in parallel: local processes by default, dask.distributed on request.

A sweep or a Monte Carlo run is a list of independent tasks (plain, picklable data) and one
top-level function applied to each. :func:`run_tasks` hands them to an executor and collects
the results **in task order**, whatever order they finish in, so the outcome does not depend
on the executor or on scheduling:

- ``"local"``: a :class:`concurrent.futures.ProcessPoolExecutor` (``fork`` start method where
  the platform has it, 2 workers unless told otherwise). Processes, not threads: CasADi's
  evaluation holds the GIL and its own thread maps were slower than serial on these loops.
- ``"dask"``: a :class:`distributed.Client`, on the scheduler at ``scheduler`` when given (a
  short connect timeout turns an unreachable address into a :class:`ParameterError` within a
  few seconds), else on a :class:`distributed.LocalCluster` started and stopped here.

An interruption (``KeyboardInterrupt`` while collecting) cancels what has not finished and
returns a :class:`Batch` that keeps every completed result and says it is incomplete. So does a
dask scheduler that goes away mid-run (the client loses its connection and dask cancels every
unfinished task): the Batch keeps the finished results and ``lost`` says, in one line, what was
lost and after how many tasks.

Every local worker process dies with its parent (:func:`die_with_parent`): after a ``kill -9``
of the workbench no worker keeps computing, holds its lock or writes results later. The worker
processes of a LocalCluster do too, by distributed's own mechanism: each holds the read end of
a pipe whose write end only the parent keeps, and exits (``os._exit``) the moment it closes,
which the kernel does when the parent dies (``tests/test_robustness_kill.py`` checks both).
The workers of a scheduler given by ``--scheduler`` are not started here, so not covered.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import multiprocessing
import os
import signal
import socket
import sys
import threading
import time
import uuid
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from workbench.errors import ParameterError
from workbench.runtime.progress import Progress
from workbench.runtime.threads import one_per_worker

EXECUTORS = ("local", "dask")
DEFAULT_WORKERS = 2
CONNECT_TIMEOUT_S = 3.0
# fork: cheap, and scripts need no ``if __name__ == "__main__"`` guard; spawn where fork is absent
START_METHOD = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"


@dataclass(frozen=True)
class Batch:
    """Results of :func:`run_tasks`, in task order.

    Attributes
    ----------
    results : tuple
        One entry per task; ``None`` where the task did not finish.
    done : tuple of bool
        Whether each task finished.
    interrupted : bool
        True when collection was interrupted before every task finished.
    executor : str
        ``"local"`` or ``"dask"``.
    workers : int
        Number of worker processes used.
    lost : str or None
        Why collection stopped early when the executor itself went away (a dask scheduler
        lost mid-run), as one line; None otherwise.
    """

    results: tuple[Any, ...]
    done: tuple[bool, ...]
    interrupted: bool
    executor: str
    workers: int
    lost: str | None = None

    @property
    def complete(self) -> bool:
        """True when every task finished."""
        return all(self.done)

    def finished(self) -> list[Any]:
        """The results, in task order, for a caller that cannot go on with part of a batch:
        a batch interrupted by Ctrl-C raises KeyboardInterrupt here."""
        if self.interrupted:
            raise KeyboardInterrupt
        return list(self.results)


class SchedulerLost(Exception):
    """The dask scheduler went away: the client cancelled the unfinished tasks (internal)."""


def check_executor(executor: str, scheduler: str | None, workers: int | None) -> None:
    """Validate executor options, raising a one-line :class:`ParameterError`.

    Parameters
    ----------
    executor : str
        ``"local"`` or ``"dask"``.
    scheduler : str or None
        Dask scheduler address; only meaningful with ``executor="dask"``.
    workers : int or None
        Number of worker processes (>= 1) or None for the default.
    """
    if executor not in EXECUTORS:
        raise ParameterError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if scheduler is not None and executor != "dask":
        raise ParameterError(
            f"--scheduler needs --executor dask, got --executor {executor} with {scheduler!r}"
        )
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise ParameterError(f"--workers must be an integer >= 1, got {workers!r}")
    if workers is not None and workers < 1:
        raise ParameterError(f"--workers must be an integer >= 1, got {workers}")


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    label: str = "tasks",
    on_result: Callable[[int, Any], None] | None = None,
    quiet: bool = False,
) -> Batch:
    """Apply *fn* to every task in parallel and return the results in task order.

    Parameters
    ----------
    fn : callable
        A module-level (picklable) function of one task.
    tasks : sequence
        Picklable task descriptions.
    executor : {"local", "dask"}
        Where to run.
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:port``); without it ``"dask"``
        starts a LocalCluster and stops it afterwards.
    workers : int, optional
        Worker processes (default 2); ignored when connecting to an existing scheduler.
    label : str
        Name shown in the progress lines on stderr.
    on_result : callable, optional
        Called as ``on_result(index, result)`` in the parent as each task completes.
    quiet : bool
        Suppress progress lines.

    Returns
    -------
    Batch
        Results in task order; ``interrupted`` if a ``KeyboardInterrupt`` stopped collection,
        ``lost`` if the dask scheduler went away before every task finished.

    Raises
    ------
    ParameterError
        Bad executor options, dask missing, or an unreachable scheduler.
    Exception
        Whatever a task raised (the remaining tasks are cancelled first).
    """
    check_executor(executor, scheduler, workers)
    n_workers = workers or DEFAULT_WORKERS
    results: list[Any] = [None] * len(tasks)
    done = [False] * len(tasks)
    interrupted = False
    lost: str | None = None
    if not tasks:
        return Batch((), (), False, executor, n_workers)
    runner = _local if executor == "local" else _dask
    if executor == "dask" or min(n_workers, len(tasks)) > 1:  # workers that share cores
        fn = functools.partial(_as_worker, fn)
    with Progress(label, total=len(tasks), quiet=quiet) as progress:
        stream = runner(fn, tasks, scheduler, n_workers)
        try:
            for index, value in stream:
                results[index] = value
                done[index] = True
                if on_result is not None:  # first, so a task reported done has been handed over
                    on_result(index, value)
                progress.step(f"task {index} done")
        except KeyboardInterrupt:
            interrupted = True
        except SchedulerLost as exc:
            where = f"--scheduler {scheduler}" if scheduler else "the dask LocalCluster"
            lost = (
                f"{where} must stay reachable until the {label} ends, but the connection was "
                f"lost after {sum(done)} of {len(tasks)} tasks ({exc}); the output holds the "
                "finished ones"
            )
        finally:
            stream.close()  # runs the generator's cleanup: cancel, shut down
    return Batch(tuple(results), tuple(done), interrupted, executor, n_workers, lost)


def _as_worker(fn: Callable[[Any], Any], task: Any) -> Any:
    """*fn* of *task* in a worker that shares the cores with others: one solver thread
    (:func:`~workbench.runtime.threads.one_per_worker`)."""
    one_per_worker()
    return fn(task)


# ---------------------------------------------------------------- local processes


#: prctl option: signal sent to this process when its parent dies (Linux, <sys/prctl.h>).
_PR_SET_PDEATHSIG = 1
#: Seconds between two checks of the parent by the watchdog thread.
WATCHDOG_S = 0.5


def die_with_parent(parent: int) -> None:
    """Make this (forked) process end as soon as process *parent* ends.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    everywhere a daemon thread also checks the parent every :data:`WATCHDOG_S` seconds and
    exits at once (``os._exit``, no cleanup that could write files) when it is gone.

    Parameters
    ----------
    parent
        The process id of the parent, read before forking (``os.getpid()`` in the parent).
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(WATCHDOG_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="workbench-parent-watchdog", daemon=True).start()


def _worker_init(parent: int) -> None:
    """Worker initializer: Ctrl-C is handled by the parent; the worker dies with it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


def _local(
    fn: Callable[[Any], Any], tasks: Sequence[Any], scheduler: str | None, workers: int
) -> Generator[tuple[int, Any], None, None]:
    context = multiprocessing.get_context(START_METHOD)
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)),
        mp_context=context,
        initializer=_worker_init,
        initargs=(os.getpid(),),
    )
    futures: dict[Future[Any], int] = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
    finished = False
    try:
        pending = set(futures)
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in sorted(ready, key=futures.__getitem__):
                yield futures[future], future.result()
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)
        else:
            # the pool cancels what has not started; wait for that before ending the workers,
            # whose running tasks cannot be cancelled, so nothing lingers
            processes = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            wait([f for f in futures if not f.running()], timeout=5.0)
            for process in processes:
                with contextlib.suppress(Exception):
                    process.terminate()


def _dask(
    fn: Callable[[Any], Any], tasks: Sequence[Any], scheduler: str | None, workers: int
) -> Generator[tuple[int, Any], None, None]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ParameterError(
            "--executor dask needs dask.distributed, which is not installed "
            "(pip install 'beam-workbench[dask]')"
        ) from None
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    else:
        client = _connect(Client, scheduler)
    run = uuid.uuid4().hex[:12]
    futures = [
        client.submit(fn, task, key=f"{run}-{i}", pure=False) for i, task in enumerate(tasks)
    ]
    index = {future.key: i for i, future in enumerate(futures)}
    # a lost scheduler is reported once, by us, not by distributed's logs
    quiet = [logging.getLogger(name) for name in ("distributed", "distributed.client")]
    levels = [logger.level for logger in quiet]
    for logger in quiet:
        logger.setLevel(logging.CRITICAL)
    try:
        for future in as_completed(futures, loop=client.loop):
            if future.status == "cancelled":  # only dask cancels while we collect: it lost
                raise SchedulerLost(_cancel_reason(future))  # the scheduler
            yield index[future.key], future.result()
    finally:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        with contextlib.suppress(Exception):
            client.close(timeout=CONNECT_TIMEOUT_S)
        if cluster is not None:
            cluster.close()
        for logger, level in zip(quiet, levels, strict=True):
            logger.setLevel(level)


def _cancel_reason(future: Any) -> str:
    """Dask's reason for cancelling *future*, e.g. ``scheduler-connection-lost``."""
    try:
        future.result()
    except Exception as exc:
        text = str(exc)
        marker = "for reason: "
        if marker in text:
            return text.split(marker, 1)[1].split()[0].rstrip(".")
        return text.splitlines()[0] if text else type(exc).__name__
    return "cancelled"


def _connect(client_type: Any, scheduler: str) -> Any:
    """A Client on *scheduler*, or a ParameterError after :data:`CONNECT_TIMEOUT_S` seconds."""
    _probe(scheduler)
    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        return client_type(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except Exception as exc:  # OSError, TimeoutError, ValueError for a malformed address
        raise _unreachable(scheduler, exc) from None
    finally:
        quiet.setLevel(level)


def _probe(scheduler: str) -> None:
    """Open and close a TCP connection to a ``tcp://host:port`` scheduler, with a short timeout.

    Refused or unroutable addresses fail here in at most :data:`CONNECT_TIMEOUT_S` seconds, before
    a dask Client (whose failed construction leaves noisy half-built objects) is created.
    """
    from distributed.comm.addressing import get_address_host_port, parse_address

    try:
        protocol, _ = parse_address(scheduler)
        if protocol != "tcp":
            return
        host, port = get_address_host_port(scheduler)
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except Exception as exc:  # ValueError (malformed), OSError (refused, timeout, no route)
        raise _unreachable(scheduler, exc) from None


def _unreachable(scheduler: str, exc: Exception) -> ParameterError:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return ParameterError(
        f"--scheduler must be the address of a reachable dask scheduler, got {scheduler!r} "
        f"(no connection within {CONNECT_TIMEOUT_S:g} s: {reason})"
    )
