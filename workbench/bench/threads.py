"""``workbench bench --only solver_threads``: an adaptive certificate on two solver threads
against the same certificate on one (the peer), each cold in a fresh process.

The storage LMIs of a round are solved on :func:`~workbench.runtime.threads.solver_threads`
threads (:meth:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver.solve_many`). Each
case certifies one loop through :func:`~workbench.worstcase.certify.dispatch.certify_bound` in a
new process with ``WORKBENCH_SOLVER_THREADS`` 1 and then 2 (so nothing either one computed is
kept for the other), and times the certificate alone, imports and the loop's build excluded;
the pair is repeated, in turn, the case's number of times and each time is the median (this
machine's speed drifts by 15-30 % over an hour). Every run must give the same bound, bit for
bit, and be certified: the thread count changes the time and never a number. ``ratio`` is the
slowest case's one-thread time over its two-thread time (above 1: two threads are faster).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
from typing import Any

from workbench.runtime.threads import VARIABLE

#: (controller, plant, dbar, repeats) of the default study: the paper's loop three times (about
#: 30 s a pair), the truth plant's once (about 65 s).
CASES: tuple[tuple[str, str, float, int], ...] = (
    ("mrac_smc", "design", 1.0, 3),
    ("mrac_smc", "truth", 1.0, 1),
)

_CHILD = r"""
import json, sys, time
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import build_problem
controller, plant, dbar, overrides = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
study = with_overrides(load_study(), json.loads(overrides))
problem = build_problem(study, controller=controller, plant=plant, dbar=dbar, jit=False)
t0 = time.perf_counter()
cert = certify_bound(problem)
seconds = time.perf_counter() - t0
bound = None if cert.bound is None else float(cert.bound).hex()
print(json.dumps({"seconds": seconds, "bound": bound, "certified": cert.certified}))
"""


def _certify(case: tuple[str, str, float, int], threads: int, overrides: dict[str, Any]) -> Any:
    controller, plant, dbar, _ = case
    env = {**os.environ, VARIABLE: str(threads)}
    args = [sys.executable, "-c", _CHILD, controller, plant, repr(dbar), json.dumps(overrides)]
    run = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
    if run.returncode != 0:
        raise RuntimeError(f"the certificate process failed: {run.stderr.strip()[-500:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def solver_threads(
    cases: tuple[tuple[str, str, float, int], ...] = CASES, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Each of *cases* on one thread and on two (see the module docstring); *overrides* are
    study overrides (``with_overrides``) applied to the default study first."""
    rows: dict[str, Any] = {}
    for case in cases:
        runs = [
            (_certify(case, 1, overrides or {}), _certify(case, 2, overrides or {}))
            for _ in range(max(1, case[3]))
        ]
        every = [r for pair in runs for r in pair]
        one = statistics.median(a["seconds"] for a, _ in runs)
        two = statistics.median(b["seconds"] for _, b in runs)
        bound = every[0]["bound"]
        rows[f"{case[0]}_{case[1]}_dbar{case[2]:g}"] = {
            "one_thread_s": one,
            "two_threads_s": two,
            "ratio": one / two,
            "runs": len(runs),
            "bound": None if bound is None else float.fromhex(bound),
            "certified": all(r["certified"] for r in every),
            "identical": all(r["bound"] == bound for r in every),
        }
    slowest = max(rows.values(), key=lambda r: r["two_threads_s"])
    return {
        "workbench_s": slowest["two_threads_s"],
        "peer": "the same certificate on one solver thread",
        "peer_s": slowest["one_thread_s"],
        "ratio": slowest["ratio"],
        "all_identical": all(r["identical"] for r in rows.values()),
        "cases": rows,
        "note": "median wall seconds of the certificate alone, each in a fresh process",
    }
