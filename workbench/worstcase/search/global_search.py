r"""Global search over parametrised disturbance families, and the random-signal baseline.

Families (amplitude :math:`\bar d`, sampled at the grid cells' midpoints, then made feasible by
:meth:`WorstCaseProblem.project`):

``sinusoid``   :math:`\bar d \sin(2\pi f t + \varphi)`;
``square``     :math:`\bar d\,\mathrm{sign}\sin(2\pi f t + \varphi)` (periodic bang-bang);
``chirp``      :math:`\bar d \sin(\varphi + 2\pi(f_0 t + (f_1 - f_0) t^2 / 2T))`;
``multisine``  three components :math:`\sum_i a_i \sin(2\pi f_i t + \varphi_i)` scaled so that
               :math:`\sum_i |a_i| = \bar d`;
``bangbang``   :math:`\pm\bar d` with :data:`SWITCHES` switching times anywhere in ``[0, T]``.

Frequencies are searched on a log scale between ``1/T`` and the smaller of the grid's Nyquist
frequency and twice the loop plant's highest natural frequency. Each family gets an equal share of
the budget and is searched with scipy's ``differential_evolution`` (Latin hypercube start that
includes the family tuned to the plant's first natural frequency, no gradient polish, fixed
seed); the budget is enforced exactly by counting simulations.

The random baseline draws, at the same budget, seeded random telegraph signals (``±dbar`` with
exponentially distributed hold times of random mean) and uniformly random cell values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from workbench.worstcase.problem import BudgetExhausted, SearchOutcome, Tracker, WorstCaseProblem

FAMILIES = ("sinusoid", "square", "chirp", "multisine", "bangbang")
SWITCHES = 12


def frequency_range(problem: WorstCaseProblem) -> tuple[float, float]:
    """``(f_min, f_max)`` in Hz searched by the frequency families."""
    f_lo = 1.0 / problem.horizon
    f_hi = 0.5 / problem.grid
    if problem.natural_frequencies_hz:
        f_hi = min(f_hi, 2.0 * max(problem.natural_frequencies_hz))
    return f_lo, max(f_hi, 2 * f_lo)


def family_signal(problem: WorstCaseProblem, family: str, p: np.ndarray) -> np.ndarray:
    """Cell values of *family* at parameters *p* (each in ``[0, 1]``), made feasible."""
    t = problem.cell_times + 0.5 * problem.grid
    f_lo, f_hi = frequency_range(problem)

    def freq(u: float) -> float:
        return float(f_lo * (f_hi / f_lo) ** u)

    two_pi = 2 * math.pi
    if family == "sinusoid":
        d = np.sin(two_pi * freq(p[0]) * t + two_pi * p[1])
    elif family == "square":
        d = np.sign(np.sin(two_pi * freq(p[0]) * t + two_pi * p[1]))
    elif family == "chirp":
        f0, f1 = freq(p[0]), freq(p[1])
        d = np.sin(two_pi * p[2] + two_pi * (f0 * t + (f1 - f0) * t**2 / (2 * problem.horizon)))
    elif family == "multisine":
        weights = np.asarray(p[6:9], float) + 1e-9
        parts = [
            weights[i] * np.sin(two_pi * freq(p[2 * i]) * t + two_pi * p[2 * i + 1])
            for i in range(3)
        ]
        d = np.sum(parts, axis=0) / weights.sum()
    elif family == "bangbang":
        switches = np.sort(np.asarray(p[1:], float)) * problem.horizon
        count = np.searchsorted(switches, t)
        d = (1.0 if p[0] >= 0.5 else -1.0) * (-1.0) ** count
    else:  # pragma: no cover - guarded by FAMILIES
        raise ValueError(family)
    return problem.project(problem.dbar * d)


def _dimension(family: str) -> int:
    return {"sinusoid": 2, "square": 2, "chirp": 3, "multisine": 9, "bangbang": 1 + SWITCHES}[
        family
    ]


def _resonant_guess(problem: WorstCaseProblem, family: str) -> np.ndarray:
    """One member of the initial population: the family tuned to the first natural frequency."""
    dim = _dimension(family)
    guess = np.full(dim, 0.5)
    if not problem.natural_frequencies_hz or family == "bangbang":
        return guess
    f_lo, f_hi = frequency_range(problem)
    f1 = min(max(problem.natural_frequencies_hz[0], f_lo), f_hi)
    u = math.log(f1 / f_lo) / math.log(f_hi / f_lo)
    if family in ("sinusoid", "square", "multisine"):
        guess[0] = u
    elif family == "chirp":
        guess[:2] = u
    return guess


def _search_family(
    problem: WorstCaseProblem,
    tracker: Tracker,
    family: str,
    budget: int,
    seed: int,
    evaluate: Callable[[np.ndarray], float],
) -> dict[str, Any]:
    dim = _dimension(family)
    start = tracker.simulations
    stop_at = start + budget
    best: dict[str, Any] = {"value": -math.inf, "params": None}

    def cost(p: np.ndarray) -> float:
        if tracker.simulations >= stop_at:
            raise BudgetExhausted
        value = evaluate(family_signal(problem, family, p))
        if value > best["value"]:
            best["value"], best["params"] = value, [float(v) for v in p]
        return -value if math.isfinite(value) else -1e300

    popsize = max(1, min(8, budget // (4 * dim)))  # total population: popsize * dim
    try:
        differential_evolution(
            cost,
            bounds=[(0.0, 1.0)] * dim,
            x0=_resonant_guess(problem, family),
            maxiter=10**6,
            popsize=popsize,
            init="latinhypercube",
            polish=False,
            seed=seed,
            tol=0.0,
            atol=0.0,
        )
    except BudgetExhausted:
        pass
    return {
        "family": family,
        "simulations": tracker.simulations - start,
        "best": best["value"],
        "params": best["params"],
    }


def global_search(
    problem: WorstCaseProblem,
    *,
    budget: int,
    seed: int = 0,
    families: tuple[str, ...] = FAMILIES,
    progress: Any = None,
) -> SearchOutcome:
    """Differential evolution over each family in turn, sharing *budget* simulations.

    Interrupted (KeyboardInterrupt) searches return the best signal found so far.
    """
    tracker = Tracker(problem, budget, progress=progress)
    runs: list[dict[str, Any]] = []
    interrupted = False
    try:
        for i, family in enumerate(families):
            share = (budget - tracker.simulations) // (len(families) - i)
            if share < 1:
                continue
            runs.append(_search_family(problem, tracker, family, share, seed + i, tracker.evaluate))
    except KeyboardInterrupt:
        interrupted = True
    return SearchOutcome.from_tracker(
        "global", tracker, interrupted=interrupted, details={"families": runs}
    )


def random_signal(problem: WorstCaseProblem, rng: np.random.Generator) -> np.ndarray:
    """One random feasible signal: a telegraph signal or uniform cell values, held randomly."""
    n = problem.n_cells
    mean_hold = math.exp(rng.uniform(math.log(problem.grid), math.log(problem.horizon / 4)))
    holds = np.maximum(1, np.round(rng.exponential(mean_hold / problem.grid, n)).astype(int))
    edges = np.minimum(np.cumsum(holds), n)
    index = np.searchsorted(edges, np.arange(n), side="right")
    if rng.random() < 0.5:
        levels = problem.dbar * np.where(np.arange(index.max() + 1) % 2 == 0, 1.0, -1.0)
        levels *= rng.choice([-1.0, 1.0])
    else:
        levels = problem.dbar * rng.uniform(-1, 1, index.max() + 1)
    return problem.project(levels[index])


def random_search(
    problem: WorstCaseProblem, *, budget: int, seed: int = 0, progress: Any = None
) -> SearchOutcome:
    """The random-signal baseline: *budget* independent seeded random signals."""
    tracker = Tracker(problem, budget, progress=progress)
    rng = np.random.default_rng(seed)
    interrupted = False
    try:
        while tracker.simulations < budget:
            tracker.evaluate(random_signal(problem, rng))
    except BudgetExhausted:
        pass
    except KeyboardInterrupt:
        interrupted = True
    return SearchOutcome.from_tracker(
        "random", tracker, interrupted=interrupted, details={"seed": seed}
    )
