"""``workbench bench --only run_end_to_end``: the whole ``workbench run``, cold and warm."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from workbench.pipeline.run import run


def bench_run_end_to_end() -> dict[str, Any]:
    """``run_end_to_end``: the default study cold (empty cache) and warm, against the 60 s target.

    There is no peer program that produces this report, so the reference is the issue's
    target of 60 s on a 2-core machine: ``ratio`` = 60 / cold seconds (above 1 meets it).
    "Cold" means an empty results cache; compiled CasADi artefacts in the workbench's own
    cache folder may still be warm.
    """
    from workbench.study.model import load_study

    study = load_study()
    folder = Path(tempfile.mkdtemp(prefix="workbench-bench-"))
    try:
        t0 = time.perf_counter()
        cold = run(study, out=folder, quiet=True)
        cold_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        run(study, out=folder, quiet=True)
        warm_s = time.perf_counter() - t1
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    statuses = {s["name"]: s["status"] for s in cold.data["steps"]}
    return {
        "workbench_s": cold_s,
        "peer": "target: 60 s on 2 cores (no peer tool renders this report)",
        "peer_s": 60.0,
        "ratio": 60.0 / cold_s,
        "warm_s": warm_s,
        "steps": statuses,
    }
