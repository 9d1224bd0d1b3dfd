"""``workbench bench --only certified_region``: the adaptive loops' certificates against dbar.

The default study's ``mrac`` and ``mrac_smc`` at every ``dbar`` of the report's region grid
(:data:`~workbench.study.sections.runs.REGION_DBARS`, 0.25 to 4), on the design plant, objective
``peak``, the study's horizon. At each point the gradient search (the study's budget and starts,
a lower bound on the worst peak) is run and the loop certified
(:func:`~workbench.worstcase.certify.dispatch.certify_bound`, the one certification mechanism).
Where the search finds a non-finite peak (no certificate is asked for there), or one
:data:`~workbench.pipeline.brackets.GROWTH` times above the linear scaling of its peak at the
study's ``dbar``, the loop counts as diverging there (the falsified edge), as in the report's
region figure. The points run through :func:`workbench.runtime.executors.run_tasks` (local
processes).

Reported per controller: every point (``found``, ``bound``, ``found_over_bound``, the method and
the reason of a missing bound, the seconds of search and certificate), ``certified_fraction``
over the points where the search finds the loop bounded (target 1), ``worst_found_over_bound``
over the certified points (target >= 0.9), the last certified ``dbar`` and the first diverging
one. ``ratio`` is the certified fraction of both loops together over the target 1.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

from workbench.study.model import Study, load_study

__all__ = ["CONTROLLERS", "TARGET_RATIO", "certified_region", "region_task", "summarise"]

CONTROLLERS = ("mrac", "mrac_smc")
#: found / bound the issue's target asks of every certified point.
TARGET_RATIO = 0.9


def region_task(task: tuple[Study, str, float]) -> dict[str, Any]:
    """Picklable unit: search and (where the peak found is finite) certify one
    ``(study, controller, dbar)``."""
    from workbench.worstcase.certify.dispatch import certify_bound
    from workbench.worstcase.problem import build_problem
    from workbench.worstcase.search.driver import run_method

    study, controller, dbar = task
    problem = build_problem(study, controller=controller, objective="peak", dbar=dbar)
    w = study.worstcase
    t0 = time.perf_counter()
    found = run_method(problem, "ocp", budget=w.budget, starts=w.starts, quiet=True).best_value
    t1 = time.perf_counter()
    record: dict[str, Any] = {
        "controller": controller,
        "dbar": dbar,
        "found": float(found) if math.isfinite(found) else None,
        "search_s": t1 - t0,
    }
    if not math.isfinite(found):
        return {**record, "bound": None, "certified": False, "method": None,
                "reason": "the search finds a non-finite peak", "certificate_s": 0.0}  # fmt: skip
    cert = certify_bound(problem)
    certified = bool(cert.certified and cert.bound is not None)
    return {
        **record,
        "bound": cert.bound if certified else None,
        "certified": certified,
        "method": cert.method,
        "reason": None if certified else cert.reason,
        "certificate_s": time.perf_counter() - t1,
    }


def summarise(points: list[dict[str, Any] | None], own_dbar: float) -> dict[str, Any]:
    """Per controller: the points in dbar order and the figures of the module docstring; a point
    diverges where its peak is not finite or :data:`~workbench.pipeline.brackets.GROWTH` times
    above the linear scaling of the peak found at *own_dbar* (the study's)."""
    from workbench.pipeline.brackets import GROWTH

    out: dict[str, Any] = {}
    for controller in dict.fromkeys(p["controller"] for p in points if p is not None):
        mine = sorted(
            (dict(p) for p in points if p is not None and p["controller"] == controller),
            key=lambda p: p["dbar"],
        )
        reference = next((p["found"] for p in mine if p["dbar"] == own_dbar), None)
        for p in mine:
            ok = p["certified"] and p["bound"] and p["found"] is not None
            p["found_over_bound"] = p["found"] / p["bound"] if ok else None
            scaled = None if reference is None else abs(reference) * p["dbar"] / own_dbar
            p["diverges"] = p["found"] is None or (
                scaled is not None and p["found"] > GROWTH * max(scaled, 1e-300)
            )
        bounded = [p for p in mine if not p["diverges"]]
        certified = [p for p in bounded if p["certified"]]
        ratios = [p["found_over_bound"] for p in certified if p["found_over_bound"] is not None]
        diverging = [p["dbar"] for p in mine if p["diverges"]]
        out[controller] = {
            "points": mine,
            "bounded": len(bounded),
            "certified": len(certified),
            "certified_fraction": len(certified) / len(bounded) if bounded else None,
            "worst_found_over_bound": min(ratios) if ratios else None,
            "last_certified_dbar": max((p["dbar"] for p in certified), default=None),
            "first_diverging_dbar": min(diverging, default=None),
        }
    return out


def certified_region(*, study: Study | None = None, workers: int | None = None) -> dict[str, Any]:
    """The region benchmark (module docstring)."""
    from workbench.runtime.executors import run_tasks
    from workbench.study.sections.runs import REGION_DBARS

    base = study or load_study()
    tasks = [(base, c, float(d)) for c in CONTROLLERS for d in REGION_DBARS]
    t0 = time.perf_counter()
    batch = run_tasks(region_task, tasks, workers=workers, label="certified_region")
    wall = time.perf_counter() - t0
    by_loop = summarise(list(batch.results), float(base.worstcase.dbar))
    bounded = sum(s["bounded"] for s in by_loop.values())
    certified = sum(s["certified"] for s in by_loop.values())
    worst = [s["worst_found_over_bound"] for s in by_loop.values()]
    times = [p["certificate_s"] for p in batch.results if p is not None and p["method"]]
    return {
        "workbench_s": wall,
        "peer": "target: certified at every dbar where the search finds the loop bounded, "
        f"found/bound >= {TARGET_RATIO} (no peer tool)",
        "peer_s": None,
        "ratio": certified / bounded if bounded else 0.0,
        "dbar": list(REGION_DBARS),
        "interrupted": batch.interrupted,
        "seconds_per_certificate": statistics.median(times) if times else None,
        "worst_found_over_bound": min((w for w in worst if w is not None), default=None),
        "controllers": by_loop,
    }
