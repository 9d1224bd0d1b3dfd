"""``workbench bench --only run_end_to_end``: the whole ``workbench run``, cold and cached.

Both runs are new processes (``python -m workbench run --json``), as a user starts them:

* *cold*: empty JIT and results caches (``$WORKBENCH_CACHE`` a new, empty folder) and a new
  reports folder, PDF included;
* *cached*: the same command again, every step and the report reused.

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
        "report_s": data.get("report_s"),
    }


def bench_run_end_to_end() -> dict[str, Any]:
    """``run_end_to_end``: the default study cold, then cached, each in a new process.

    ``workbench_s`` is the cold run's wall time, ``peer_s`` the cold budget and ``ratio`` =
    budget / cold seconds; ``cached_s`` and ``cached_ratio`` are the second run's. ``cold`` and
    ``cached`` hold each run's details (:func:`timed_run`).
    """
    folder = Path(tempfile.mkdtemp(prefix="workbench-bench-"))
    try:
        cold = timed_run(folder / "reports", folder / "cache")
        cached = timed_run(folder / "reports", folder / "cache")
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
        "cold": cold,
        "cached": cached,
        "steps": cold["steps"],
    }
