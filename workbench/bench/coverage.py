"""``workbench bench --only certified_coverage``: how much of the design space gets a certificate.

A seeded Latin hypercube of :data:`DESIGNS` design points over the study's ``[design.ranges]``
(the same parameters and mapping as ``workbench design``, :mod:`workbench.design.space`), at
``dbar = 1`` on the design plant. For each point the ``mrac_smc`` loop is searched (the gradient
search of ``workbench design``, a lower bound on the worst peak) and certified
(:func:`workbench.design.bound.certified_bound`, the one certification mechanism). The points
run through :func:`workbench.runtime.executors.run_tasks`, on local processes or a Dask
scheduler.

Reported: ``certified_fraction`` (target >= 0.95), ``found_over_bound`` (median and worst over
the certified points, target worst >= 0.9), ``seconds_per_certificate`` (median; target <= 30 s)
and, for every point that got no bound, its parameters and the reason. There is no peer tool
that certifies these loops, so ``ratio`` is the certified fraction over the 0.95 target.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np
from scipy.stats import qmc

from workbench.study.model import Study, load_study, with_overrides

__all__ = ["DBAR", "DESIGNS", "SEED", "TARGET_FRACTION", "certified_coverage", "coverage_task"]

DESIGNS = 64
SEED = 0
DBAR = 1.0
TARGET_FRACTION = 0.95
CONTROLLER = "mrac_smc"


def design_points(study: Study, designs: int, seed: int) -> list[dict[str, float]]:
    """*designs* full design points, a Latin hypercube over the free ranges (rounded values)."""
    from workbench.design.space import bounds, point

    box = np.array(bounds(study), float).reshape(-1, 2)
    unit = qmc.LatinHypercube(d=len(box), seed=seed).random(designs)
    return [point(study, box[:, 0] + u * (box[:, 1] - box[:, 0])) for u in unit]


def point_record(found: float, cert: Any, search_s: float, certificate_s: float) -> dict[str, Any]:
    """One point's record of a certifying benchmark: the found peak, the certificate's bound
    (None unless certified), method and reason, and the search's and certificate's seconds."""
    return {
        "found": found,
        "bound": cert.bound if cert.certified else None,
        "certified": bool(cert.certified and cert.bound is not None),
        "method": cert.method,
        "reason": None if cert.certified else cert.reason,
        "search_s": search_s,
        "certificate_s": certificate_s,
    }


def run_points(
    task: Any, tasks: list[Any], *, label: str, executor: str, scheduler: str | None,
    workers: int | None,
) -> tuple[list[Any], float, bool]:  # fmt: skip
    """*task* over *tasks* on the executors: the records (None where interrupted), the wall
    seconds and whether the batch was interrupted."""
    from workbench.runtime.executors import run_tasks

    t0 = time.perf_counter()
    batch = run_tasks(
        task, tasks, executor=executor, scheduler=scheduler, workers=workers, label=label
    )
    return list(batch.results), time.perf_counter() - t0, bool(batch.interrupted)


def coverage_task(task: tuple[Study, dict[str, float]]) -> dict[str, Any]:
    """Picklable unit: search and certify one design point; times kept apart."""
    from workbench.design.bound import certified_bound
    from workbench.design.evaluate import SEARCH_BUDGET, worst_case
    from workbench.design.space import apply
    from workbench.worstcase.problem import build_problem

    study, values = task
    cand = apply(study, values)
    t0 = time.perf_counter()
    found = worst_case(cand, budget=SEARCH_BUDGET, search=True)["found"]
    t1 = time.perf_counter()
    cert = certified_bound(build_problem(cand, controller=CONTROLLER, objective="peak"))
    t2 = time.perf_counter()
    return {"parameters": dict(values), **point_record(found, cert, t1 - t0, t2 - t1)}


def summarise(points: list[dict[str, Any]]) -> dict[str, Any]:
    """The ``certified_coverage`` document of ``workbench bench`` from the per-point records."""
    done = [p for p in points if p is not None]
    certified = [p for p in done if p["certified"]]
    ratios = [
        p["found"] / p["bound"]
        for p in certified
        if p["bound"] and p["found"] is not None and math.isfinite(p["found"])
    ]
    return {
        "designs": len(points),
        "finished": len(done),
        "certified": len(certified),
        "certified_fraction": len(certified) / len(points) if points else 0.0,
        "found_over_bound": {
            "median": statistics.median(ratios) if ratios else None,
            "worst": min(ratios) if ratios else None,
        },
        "seconds_per_certificate": statistics.median(p["certificate_s"] for p in done)
        if done
        else None,
        "uncertified": [
            {"parameters": p["parameters"], "reason": p["reason"]}
            for p in done
            if not p["certified"]
        ],
    }


def certified_coverage(
    *,
    designs: int = DESIGNS,
    seed: int = SEED,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    study: Study | None = None,
) -> dict[str, Any]:
    """The coverage benchmark (module docstring); ``points`` lists every design's record."""
    base = with_overrides(study or load_study(), {"worstcase.dbar": DBAR})
    points = design_points(base, designs, seed)
    records, wall, interrupted = run_points(
        coverage_task,
        [(base, values) for values in points],
        label="certified_coverage",
        executor=executor,
        scheduler=scheduler,
        workers=workers,
    )
    summary = summarise(records)
    return {
        "workbench_s": wall,
        "peer": f"target: {TARGET_FRACTION:.0%} of the designs certified (no peer tool)",
        "peer_s": None,
        "ratio": summary["certified_fraction"] / TARGET_FRACTION,
        "controller": CONTROLLER,
        "dbar": DBAR,
        "seed": seed,
        "interrupted": interrupted,
        **summary,
        "points": records,
    }
