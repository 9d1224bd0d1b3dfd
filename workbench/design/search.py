r"""The outer search of ``workbench design``: differential evolution over the design space.

Optimiser: :func:`scipy.optimize.differential_evolution` (fixed ``seed``, Latin-hypercube
initial population, ``updating="deferred"``). Why: the objective is an expensive black box of
5-8 bounded parameters that is not smooth (an SMC ``tanh``, a worst case over signals, the
constraint that switches the certificate off); DE needs no gradients, copes with that, evaluates
each generation as one batch, which maps directly onto :func:`workbench.runtime.executors.run_tasks`
(local processes or Dask) through its ``workers`` map hook, and is reproducible with a seed.
CMA-ES (``cma``) batches as well but is not a dependency of the workbench and adapts a
covariance that a few dozen evaluations cannot estimate; scipy already is one.

Objective. ``certified_peak``: the certified bound of ``mrac_smc``'s worst-case peak. The
certifier (the excursion fixed point with its validated re-check) costs tens of seconds per
design on these machines, too much for every candidate of a 5-minute search on 2 cores, and its
bounds sit within a few per cent of the peaks found (found/bound 0.93 on the paper's design,
0.96 on the redesign). So the search ranks each candidate by its found peak; the Pareto points
(found peak against control RMS) and the input design are then certified, then every other
feasible candidate whose found peak (a lower bound on its worst peak) does not exceed the best
certified bound so far (:func:`workbench.design.ranking.rank_by_bound`), and the chosen design
is the candidate with the smallest certified bound. Only certified values are reported as
bounds; a point the certifier cannot bound has ``bound: null`` with the reason.
``control_rms``: the pooled control RMS over Figs 2-6, with the found peak not above the input
design's as an extra constraint. Constraints (strict KYP margin, actuator limit) enter as a
penalty above every feasible value, so infeasible candidates always rank below feasible ones.

The found peak of each candidate is one simulation of the linearised worst signal
(:func:`workbench.design.evaluate.sign_signal`); the chosen design is searched again with the
gradient method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from workbench.design.evaluate import SEARCH_BUDGET, evaluate_task
from workbench.design.journal import run_tasks
from workbench.design.space import bounds, free, point
from workbench.errors import ParameterError
from workbench.study.model import Study

PENALTY = 1e3


@dataclass(frozen=True)
class Mode:
    """How candidates are ranked inside the search.

    ``objective``: ``certified_peak`` or ``control_rms``. ``reference`` (``control_rms``): the
    input design's found worst-case peak, an upper limit on the candidates'.
    """

    objective: str
    reference: float | None

    @property
    def used(self) -> str:
        if self.objective == "control_rms":
            return "control RMS (found peak at most the input design's)"
        return (
            "certified bound of every candidate that can still win (found peak inside the search)"
        )


def peak_of(rec: dict[str, Any], mode: Mode) -> float | None:
    """The worst-case figure the search ranks a candidate by: its found peak."""
    value = rec.get("found")
    return None if value is None else float(value)


def score(rec: dict[str, Any], mode: Mode) -> float:
    """Penalised objective (smaller is better); infeasible candidates above every feasible one."""
    violated = list(rec.get("violated", []))
    peak = peak_of(rec, mode)
    if not violated and peak is None:
        violated.append("worst-case peak")
    if mode.reference is not None and peak is not None and peak > mode.reference:
        violated.append("worst-case peak of the input design")
    if violated:
        return PENALTY * (1 + len(violated) + float(min(rec.get("violation", 1.0), 1e3)))
    value = rec["control_rms"] if mode.objective == "control_rms" else peak
    return float(value) if value is not None and math.isfinite(value) else PENALTY


def dominated(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether *a* is dominated by *b* (both minimised)."""
    return b[0] <= a[0] and b[1] <= a[1] and b != a


def pareto_layers(points: list[tuple[float, float]], at_least: int) -> list[int]:
    """Indices of the non-dominated points, then of the next layers until *at_least* are taken.

    Within a layer the points are ordered by the first coordinate.
    """
    left = list(range(len(points)))
    chosen: list[int] = []
    while left and len(chosen) < at_least:
        layer = [i for i in left if not any(dominated(points[i], points[j]) for j in left)]
        layer.sort(key=lambda i: points[i])
        chosen += layer
        left = [i for i in left if i not in layer]
    return chosen


def search(
    study: Study, *, mode: Mode, executor: str, scheduler: str | None, workers: int | None
) -> dict[str, Any]:
    """Run the differential evolution; every evaluated candidate in evaluation order.

    Returns
    -------
    dict
        ``records`` (one per candidate), ``generations``, ``population``, ``nfev``.
    """
    names = free(study)
    if not names:
        raise ParameterError(
            "design.ranges must give at least one parameter a range with low < high, got none "
            f"(parameters: {', '.join(sorted(study.design.ranges)) or 'no ranges'})"
        )
    n = len(names)
    population = max(5, 2 * n)
    generations = max(0, study.design.budget // population - 1)
    records: list[dict[str, Any]] = []
    run_opts: dict[str, Any] = {"executor": executor, "scheduler": scheduler, "workers": workers}

    def evaluate_all(_func: Any, xs: Any) -> list[float]:
        xs = [np.asarray(x, float) for x in xs]
        tasks = [(study, point(study, x), SEARCH_BUDGET, False, False) for x in xs]
        results = run_tasks(evaluate_task, tasks, label="design candidates", **run_opts).finished()
        records.extend(results)
        return [score(r, mode) for r in results]

    rng = np.random.default_rng(study.design.seed)
    lo = np.array([b[0] for b in bounds(study)])
    hi = np.array([b[1] for b in bounds(study)])
    # Latin hypercube start, drawn here so that the population size is exactly `population`
    cells = np.argsort(rng.random((population, n)), axis=0) + rng.random((population, n))
    init = lo + (hi - lo) * cells / population
    result = differential_evolution(
        lambda x: 0.0,  # never called: every evaluation goes through `workers`
        bounds=list(zip(lo, hi, strict=True)),
        init=init,
        maxiter=generations,
        seed=study.design.seed,
        polish=False,
        updating="deferred",
        workers=evaluate_all,
        tol=0.0,
        atol=0.0,
    )
    return {
        "records": records,
        "generations": generations,
        "population": population,
        "nfev": int(result.nfev),
        "parameters": names,
    }
