"""``workbench bench --only run_end_to_end``: the whole ``workbench run``, cold and cached.

Both runs are new processes (``python -m workbench run --json``), as a user starts them:

* *cold*: empty JIT and results caches (``$WORKBENCH_CACHE`` a new, empty folder) and a new
  reports folder, PDF included;
* *cached*: the same command again, every step and the report reused.

Both run with Python's bytecode cache on, as a user's install has it
(``PYTHONDONTWRITEBYTECODE`` is removed from their environment).

There is no peer program that renders this report, so the references are the budgets of a
2-core machine: :data:`COLD_BUDGET_S` for the first run and :data:`CACHED_BUDGET_S` for the
second. ``ratio`` (= ``cold_ratio``) and ``cached_ratio`` are budget / seconds, above 1 when
the budget is met. The CPU seconds of each run (the process and its workers) and the load
average before it are reported too, since wall times on a shared machine depend on what else
runs.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: Seconds a first run may take on 2 cores, from empty caches, PDF included.
COLD_BUDGET_S = 30.0
#: Seconds a second run (a new process, everything cached) may take.
CACHED_BUDGET_S = 1.0
#: The command both runs start (the reports folder is appended).
COMMAND = (sys.executable, "-m", "workbench", "run", "--json", "--out")


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_run(out: Path, cache: Path) -> dict[str, Any]:
    """One ``workbench run`` into *out* with ``$WORKBENCH_CACHE`` = *cache*, in a new process.

    Returns
    -------
    dict
        ``wall_s``, ``cpu_s`` (of the process and the workers it waited for), ``load_before``
        (1-minute load average), ``steps`` (name -> status) and ``report_s`` from the run's
        JSON document.

    Raises
    ------
    RuntimeError
        When the run exits with another status than 0 (its last line of stderr is named).
    """
    env = {**os.environ, "WORKBENCH_CACHE": str(cache)}
    env.pop("WORKBENCH_PROGRESS", None)
    # a user's Python keeps the bytecode it compiles (pip compiles it at install); a shell that
    # turns that off would charge the cached run for compiling every module again
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    load = os.getloadavg()[0]
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    done = subprocess.run([*COMMAND, str(out)], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu = _children_cpu_s() - cpu0
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"workbench run exited with status {done.returncode}: {last}")
    data = json.loads(done.stdout)  # the run's data, with its provenance
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "load_before": load,
        "steps": {s["name"]: s["status"] for s in data["steps"]},
        "step_cpu_s": {s["name"]: s["cpu_s"] for s in data["steps"] if "cpu_s" in s},
        "report_s": data.get("report_s"),
        "report_cpu_s": data.get("report_cpu_s"),
    }


def idle_estimate_s(step_cpu_s: dict[str, float], report_cpu_s: float, workers: int = 2) -> float:
    """Seconds the run would take on *workers* idle cores: its steps' CPU seconds scheduled as
    the run schedules them (:func:`workbench.pipeline.runner.priorities`, ``Step.after``),
    then the report's.

    Less dependent on what else runs than the wall time (a loaded machine stretches the wall,
    not the CPU seconds); it leaves out the parent's own work while the steps run.
    """
    import heapq

    from workbench.pipeline import runner
    from workbench.pipeline.run import plan_steps
    from workbench.results.store import ReportPaths
    from workbench.study.model import load_study

    plan = plan_steps(load_study(), ReportPaths(Path(tempfile.gettempdir()) / "unused"))
    steps = [s for s in plan if s.name in step_cpu_s]
    previous = {name: {"compute_s": seconds} for name, seconds in step_cpu_s.items()}
    rank = runner.priorities(steps, previous)
    pending = [(s, "") for s in sorted(steps, key=lambda s: -rank[s.name])]
    running: list[tuple[float, str]] = []  # (finish time, step name), a heap
    clock, end = 0.0, 0.0
    while pending or running:
        while pending and len(running) < workers:
            index = runner.next_ready(pending, {name for _, name in running})
            if index is None:
                break
            step, _ = pending.pop(index)
            heapq.heappush(running, (clock + step_cpu_s[step.name], step.name))
        clock, _ = heapq.heappop(running)
        end = max(end, clock)
    return end + report_cpu_s


def bracket_numbers(reports: Path) -> dict[str, Any]:
    """The certified bound and the found peak of every controller (``worstcase-bounds``) and
    the certified region, from the saved run in *reports*: what a faster run must keep."""
    saved = reports / "paper" / "results" / "worstcase-bounds" / "result.json"
    try:
        rows = json.loads(saved.read_text())["data"]["controllers"]
    except (OSError, ValueError, KeyError):
        return {}
    keys = ("bound", "found", "certified", "region", "region_found")
    return {name: {k: row.get(k) for k in keys} for name, row in rows.items()}


def bench_run_end_to_end() -> dict[str, Any]:
    """``run_end_to_end``: the default study cold, then cached, each in a new process.

    ``workbench_s`` is the cold run's wall time, ``peer_s`` the cold budget and ``ratio`` =
    budget / cold seconds; ``cached_s`` and ``cached_ratio`` are the second run's. ``cold`` and
    ``cached`` hold each run's details (:func:`timed_run`); ``cold_cpu_s`` is the cold run's CPU
    seconds and ``cold_idle_estimate_s`` what its steps' CPU seconds give on two idle cores
    (:func:`idle_estimate_s`); ``brackets`` the certified bounds and found peaks it computed
    (:func:`bracket_numbers`).
    """
    folder = Path(tempfile.mkdtemp(prefix="workbench-bench-"))
    try:
        cold = timed_run(folder / "reports", folder / "cache")
        cached = timed_run(folder / "reports", folder / "cache")
        brackets = bracket_numbers(folder / "reports")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "workbench_s": cold["wall_s"],
        "peer": f"budgets on 2 cores: {COLD_BUDGET_S:g} s from empty caches, "
        f"{CACHED_BUDGET_S:g} s cached (no peer tool renders this report)",
        "peer_s": COLD_BUDGET_S,
        "ratio": COLD_BUDGET_S / cold["wall_s"],
        "cold_s": cold["wall_s"],
        "cold_ratio": COLD_BUDGET_S / cold["wall_s"],
        "cached_s": cached["wall_s"],
        "cached_budget_s": CACHED_BUDGET_S,
        "cached_ratio": CACHED_BUDGET_S / cached["wall_s"],
        "all_cached": all(s == "cached" for s in cached["steps"].values()),
        "cold_cpu_s": cold["cpu_s"],
        "cold_idle_estimate_s": idle_estimate_s(cold["step_cpu_s"], cold["report_cpu_s"] or 0.0)
        if cold["step_cpu_s"]
        else None,
        "brackets": brackets,
        "cold": cold,
        "cached": cached,
        "steps": cold["steps"],
    }
