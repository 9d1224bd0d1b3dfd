"""How many threads one process may give to its own parallel work: the storage LMIs of a round.

The adaptive certificates solve their storage LMIs in batches of independent problems
(:meth:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver.solve_many`); CLARABEL
releases the GIL while it solves, so a process that has the machine to itself solves a batch on
:func:`solver_threads` threads. Every answer depends on its own problem only, so the number of
threads changes the time, never a bound.

A process that is one of several workers sharing the cores (a step of ``workbench run``, a task
of a sweep or of ``workbench design``) is given one thread (:func:`one_per_worker`): measured on
2 cores, two workers with two threads each made a cold ``workbench run`` 6 to 14 % slower (more
CPU time, no core left to fill). ``$WORKBENCH_SOLVER_THREADS`` sets the number explicitly.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from typing import TypeVar

from workbench.errors import ParameterError

__all__ = ["DEFAULT_MAX", "VARIABLE", "on_threads", "one_per_worker", "solver_threads"]

_S = TypeVar("_S")
_T = TypeVar("_T")
_R = TypeVar("_R")

VARIABLE = "WORKBENCH_SOLVER_THREADS"
#: Threads by default: the cores this process may run on, at most this many (a batch holds six
#: LMIs; two threads halve its time, more gain little on the 3 x 2 of a round).
DEFAULT_MAX = 2


def solver_threads() -> int:
    """``$WORKBENCH_SOLVER_THREADS``, else the cores this process may use, at most
    :data:`DEFAULT_MAX`; a value that is not a positive integer is a ParameterError."""
    raw = os.environ.get(VARIABLE, "").strip()
    if not raw:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
        return max(1, min(DEFAULT_MAX, cores or 1))
    if not (raw.isdigit() and int(raw) >= 1):
        raise ParameterError(f"{VARIABLE} must be a whole number of threads >= 1, got {raw!r}")
    return int(raw)


def one_per_worker() -> None:
    """This process is one of several workers: one solver thread from now on (and in the
    processes it starts)."""
    os.environ[VARIABLE] = "1"


def on_threads(
    items: Sequence[_T],
    threads: int,
    start: Callable[[int], _S],
    do: Callable[[_S, _T], _R],
) -> list[_R]:
    """``do(state, item)`` for every item, the results in the items' order, on at most
    *threads* threads: the calling thread and helpers, each taking the next item as it becomes
    free, with the state ``start(k)`` that thread *k* made for itself (a helper makes its own
    while the calling thread already works). A helper's exception is raised in the caller once
    every thread has stopped, after at most one more item each; helpers are daemon threads. The
    results must not depend on which thread computes an item.
    """
    slots = max(1, min(threads, len(items)))
    out: list[_R | None] = [None] * len(items)
    errors: list[BaseException] = []
    taken = iter(range(len(items)))
    lock = threading.Lock()

    def work(k: int) -> None:
        try:
            state = start(k)
            while not errors:
                with lock:
                    i = next(taken, None)
                if i is None:
                    return
                out[i] = do(state, items[i])
        except BaseException as exc:  # handed to the calling thread
            errors.append(exc)

    helpers = [threading.Thread(target=work, args=(k,), daemon=True) for k in range(1, slots)]
    for t in helpers:
        t.start()
    work(0)
    for t in helpers:
        t.join()
    if errors:
        raise errors[0]
    return out  # type: ignore[return-value]  # every slot filled: no error was raised
