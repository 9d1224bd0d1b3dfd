"""Benchmarks of the worst-case search (``workbench bench``), each with its peer in the same run.

``worstcase_linear``    the gradient method on every linear loop (``open_loop``, ``fixed``,
                        ``ideal`` on the design and truth plants, the study's default grid)
                        against the analytic l1 bound (the peer is the bound's own computation):
                        found/bound (CVODES re-simulation) and seconds per loop (target >= 99.9 %
                        in under 30 s on each).
``falsification_peer``  PSY-TaLiRo (package ``staliro``) searching the same compiled closed loop
                        for the largest peak, falsifying ``always(abs(y) <= y_max)`` (an RTAMT
                        discrete-time spec on a 10 ms trace, as NOTES.md advises) with its dual
                        annealing optimiser, at the same simulation budget as our global search.
                        Both objective values are re-evaluated by the same simulator.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from workbench.study.model import Study, load_study
from workbench.worstcase.linear.bounds import linearise
from workbench.worstcase.problem import LINEAR_CONTROLLERS, WorstCaseProblem, build_problem
from workbench.worstcase.search.driver import problem_bounds, resimulate, run_method
from workbench.worstcase.search.global_search import global_search

CONTROL_POINTS = 50


LINEAR_LOOPS = tuple((c, p) for c in LINEAR_CONTROLLERS for p in ("design", "truth"))
TARGET_FRACTION, TARGET_S = 0.999, 30.0


def _linear_loop(study: Study, controller: str, plant: str, jit: bool | None) -> dict[str, Any]:
    """One linear loop as ``workbench worstcase`` runs it: build, search, CVODES check, bound."""
    t0 = time.perf_counter()
    problem = build_problem(study, controller=controller, objective="peak", plant=plant, jit=jit)
    w = study.worstcase
    out = run_method(problem, "ocp", budget=w.budget, starts=w.starts, quiet=True)
    check = resimulate(problem, out.best_d) if out.best_d is not None else None
    workbench_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    bounds = problem_bounds(problem)
    peer_s = time.perf_counter() - t1
    assert bounds is not None
    found = check["value"] if check is not None else out.best_value
    lin = linearise(problem.loop)
    return {
        "controller": controller,
        "plant": plant,
        "stable": bool(lin is not None and lin.stable),
        "grid_s": problem.grid,
        "grid_method": problem.grid_method,
        "cells": problem.n_cells,
        "found": found,
        "found_rk4": out.best_value,
        "bound": bounds["peak"],
        "bound_grid": bounds["peak_grid"],
        "fraction": found / bounds["peak"],
        "search_s": out.wall_s,
        "workbench_s": workbench_s,
        "peer_s": peer_s,
        "simulations": out.simulations,
    }


def worstcase_linear(
    study: Study | None = None,
    *,
    loops: tuple[tuple[str, str], ...] = LINEAR_LOOPS,
    jit: bool | None = None,
) -> dict[str, Any]:
    """Every linear loop (controller x plant), peak objective, the study's default grid.

    Each loop runs as ``workbench worstcase`` does (build with the JIT when the study asks,
    gradient search, CVODES re-simulation) and is compared with the analytic l1 bound, whose
    computation is the peer. ``loops`` lists the rows; the target is found/bound >= 99.9 % in
    under 30 s for every stable loop (an unstable loop's response and bound both grow without
    limit: it is listed, flagged ``stable: false``, and left out of ``fraction`` and ``passed``).
    """
    study = study or load_study()
    rows = [_linear_loop(study, c, p, jit) for c, p in loops]
    judged = [r for r in rows if r["stable"]] or rows
    workbench_s = sum(r["workbench_s"] for r in rows)
    peer_s = sum(r["peer_s"] for r in rows)
    return {
        "workbench_s": workbench_s,
        "peer": "analytic l1 bound dbar ||h||_1 (matrix exponentials)",
        "peer_s": peer_s,
        "ratio": peer_s / workbench_s,
        "loops": rows,
        "fraction": min(r["fraction"] for r in judged),
        "unstable_loops": [f"{r['controller']}/{r['plant']}" for r in rows if not r["stable"]],
        "slowest_s": max(r["workbench_s"] for r in rows),
        "target": f">= {TARGET_FRACTION} of the bound in < {TARGET_S:g} s on every loop",
        "passed": all(
            r["fraction"] >= TARGET_FRACTION and r["workbench_s"] < TARGET_S for r in judged
        ),
    }


def _staliro_search(
    problem: WorstCaseProblem, budget: int, y_max: float, seed: int
) -> tuple[np.ndarray, float, int]:
    """Run PSY-TaLiRo; returns (worst signal on the cells, its robustness, simulations)."""
    import staliro
    from staliro.optimizers import DualAnnealing
    from staliro.signals import piecewise_constant
    from staliro.specifications import rtamt

    cells = problem.cell_times
    k = problem.steps_per_cell
    t_end = (np.arange(problem.n_cells) + 1) * problem.grid

    @staliro.blackbox(step_size=problem.grid)
    def model(inputs: Any) -> Any:
        times = sorted(inputs.times)[: problem.n_cells]
        d = np.array([inputs.times[t]["d"] for t in times])
        y = problem.simulate(d).y[k - 1 :: k]
        return staliro.Trace(times=t_end.tolist(), states=[[float(v)] for v in y])

    spec = rtamt.parse_discrete(f"always (abs(y) <= {y_max!r})", {"y": 0})
    options = staliro.TestOptions(
        tspan=(0.0, problem.horizon),
        iterations=budget,
        runs=1,
        seed=seed + 1,
        signals={
            "d": staliro.SignalInput(
                control_points=[(-problem.dbar, problem.dbar)] * CONTROL_POINTS,
                factory=piecewise_constant,
            )
        },
    )
    runs = staliro.staliro(model, spec, DualAnnealing(), options)
    evaluations = runs[0].evaluations
    best = min(evaluations, key=lambda e: e.cost)
    d = np.clip(np.asarray(best.inputs.signals["d"].at_times(cells.tolist()), float), -1e300, 1e300)
    return problem.project(d), float(best.cost), len(evaluations)


def falsification_peer(study: Study | None = None, budget: int | None = None) -> dict[str, Any]:
    """Our global search and PSY-TaLiRo on the same loop (``fixed``), same budget."""
    study = study or load_study()
    budget = budget or study.worstcase.budget
    problem = build_problem(study, controller="fixed", objective="peak")
    problem.plain_simulator  # compile (or load) once, outside both timings  # noqa: B018
    t0 = time.perf_counter()
    ours = global_search(problem, budget=budget)
    workbench_s = time.perf_counter() - t0
    bounds = problem_bounds(problem)
    bound = bounds["peak"] if bounds is not None else None
    result: dict[str, Any] = {
        "workbench_s": workbench_s,
        "workbench_found": ours.best_value,
        "workbench_simulations": ours.simulations,
        "controller": "fixed",
        "budget": budget,
        "bound": bound,
    }
    try:
        import staliro  # noqa: F401
    except ImportError as exc:
        return {
            **result,
            "peer": "unavailable",
            "reason": f"staliro: {exc}",
            "peer_s": None,
            "ratio": None,
        }
    y_max = float(bound) if bound else 1.0
    t1 = time.perf_counter()
    try:
        d, robustness, sims = _staliro_search(problem, budget, y_max, seed=0)
    except Exception as exc:  # the peer failing is a benchmark outcome, not a crash
        return {
            **result,
            "peer": "unavailable",
            "reason": f"staliro failed: {exc}",
            "peer_s": None,
            "ratio": None,
        }
    peer_s = time.perf_counter() - t1
    return {
        **result,
        "peer": "PSY-TaLiRo (staliro, DualAnnealing, RTAMT discrete spec)",
        "peer_s": peer_s,
        "ratio": peer_s / workbench_s,
        "peer_found": problem.value(problem.simulate(d)),
        "peer_found_trace": y_max - robustness,
        "peer_simulations": sims,
        "peer_control_points": CONTROL_POINTS,
    }


def validated_l1() -> dict[str, Any]:
    """``validated_l1``: the validated l1 norms an adaptive certificate re-checks, against floats.

    The channels are those of ``mrac_smc`` on the paper's study (the loop transformation's float
    model at ``c = 0``, every output against every input), over the study's horizon. The workbench
    computes each with :func:`~workbench.worstcase.validated.l1.l1_upper` (proven bounds, ball
    arithmetic; its stores emptied first (:func:`~workbench.worstcase.validated.l1.forget_kept`),
    so the work the channels share is computed once, as in the certificate's re-check); the peer
    is the same integral in floating point, exact between float zero crossings
    (:func:`~workbench.worstcase.linear.bounds.l1_continuous`, not validated; the stores emptied
    again before it), for every channel. ``ratio`` = peer_s / workbench_s (below 1: the price
    of the proof);
    ``max_rel_gap`` is the largest ``(upper - float) / float`` (slightly negative when the float
    value's own rounding puts it above the proven bound), and ``bracketed`` says whether every float
    value lies within the proven bounds up to 1e-9 relative.
    """
    from workbench.worstcase.certify.adaptive.model import build_model
    from workbench.worstcase.certify.certificate import Failed
    from workbench.worstcase.linear.bounds import LinearLoop, l1_continuous
    from workbench.worstcase.validated import l1 as validated

    study = load_study()
    problem = build_problem(study, controller="mrac_smc", objective="peak")
    model = build_model(problem.loop, 0.0)
    if isinstance(model, Failed):
        return {
            "workbench_s": None,
            "peer": "float l1",
            "peer_s": None,
            "ratio": None,
            "why": model.reason,
        }
    channels = [
        (model.Bf[:, k], C, float(D[k]))
        for C, D in model.outputs_f.values()
        for k in range(model.Bf.shape[1])
        if np.any(model.Bf[:, k] != 0)
    ]
    validated.forget_kept()
    t0 = time.perf_counter()
    proven = [
        validated.l1_upper(model.Af, B, C, D, horizon=problem.horizon) for B, C, D in channels
    ]
    workbench_s = time.perf_counter() - t0
    validated.forget_kept()  # the peer finds none of the float side's decompositions kept
    t1 = time.perf_counter()
    floats = [
        l1_continuous(
            LinearLoop(model.Af, B.reshape(-1, 1), np.atleast_2d(C), D), horizon=problem.horizon
        )
        for B, C, D in channels
    ]
    peer_s = time.perf_counter() - t1
    pairs = [
        (p.lower, p.upper, f)
        for p, f in zip(proven, floats, strict=True)
        if p.upper is not None and p.lower is not None and f > 0
    ]
    return {
        "workbench_s": workbench_s,
        "peer": "float l1 between float crossings (bounds.l1_continuous), not validated",
        "peer_s": peer_s,
        "ratio": peer_s / workbench_s,
        "norms": len(channels),
        "certified": sum(p.certified for p in proven),
        "max_rel_gap": max(((hi - f) / f for _, hi, f in pairs), default=None),
        "bracketed": len(pairs) == len(channels)
        and all(lo <= f * (1 + 1e-9) and f <= hi * (1 + 1e-9) for lo, hi, f in pairs),
    }
