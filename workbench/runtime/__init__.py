"""Where and how long computations run: executors, interrupts, limits, progress.

:mod:`~workbench.runtime.executors` (local processes, or dask.distributed given a scheduler),
:mod:`~workbench.runtime.interrupts` (Ctrl-C deferred across a CasADi call),
:mod:`~workbench.runtime.limits` (the caps on sizes, budgets and memory that keep a request from
exhausting the machine) and :mod:`~workbench.runtime.progress` (progress lines on a terminal).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "EXECUTORS",
    "Batch",
    "check_executor",
    "run_tasks",
    "deferred_interrupt",
    "MAX_BOX_CERTIFICATES",
    "MAX_BUDGET",
    "MAX_ELEMENTS",
    "MAX_GRID_POINTS",
    "MAX_MODES",
    "MAX_SEEDS",
    "MAX_STARTS",
    "MAX_STEPS",
    "MAX_SWEEP_VALUES",
    "MAX_WORKERS",
    "require_memory",
    "Progress",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.runtime.executors import EXECUTORS, Batch, check_executor, run_tasks
    from workbench.runtime.interrupts import deferred_interrupt
    from workbench.runtime.limits import (
        MAX_BOX_CERTIFICATES,
        MAX_BUDGET,
        MAX_ELEMENTS,
        MAX_GRID_POINTS,
        MAX_MODES,
        MAX_SEEDS,
        MAX_STARTS,
        MAX_STEPS,
        MAX_SWEEP_VALUES,
        MAX_WORKERS,
        require_memory,
    )
    from workbench.runtime.progress import Progress

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "EXECUTORS": "workbench.runtime.executors",
        "Batch": "workbench.runtime.executors",
        "check_executor": "workbench.runtime.executors",
        "run_tasks": "workbench.runtime.executors",
        "deferred_interrupt": "workbench.runtime.interrupts",
        "MAX_BOX_CERTIFICATES": "workbench.runtime.limits",
        "MAX_BUDGET": "workbench.runtime.limits",
        "MAX_ELEMENTS": "workbench.runtime.limits",
        "MAX_GRID_POINTS": "workbench.runtime.limits",
        "MAX_MODES": "workbench.runtime.limits",
        "MAX_SEEDS": "workbench.runtime.limits",
        "MAX_STARTS": "workbench.runtime.limits",
        "MAX_STEPS": "workbench.runtime.limits",
        "MAX_SWEEP_VALUES": "workbench.runtime.limits",
        "MAX_WORKERS": "workbench.runtime.limits",
        "require_memory": "workbench.runtime.limits",
        "Progress": "workbench.runtime.progress",
    },
)
