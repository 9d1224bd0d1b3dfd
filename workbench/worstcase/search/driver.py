"""Search the worst bounded disturbance, check it, bound it (``workbench worstcase``).

One function per step: :func:`run_method` (``ocp`` | ``global`` | ``random`` on the same
:class:`~workbench.worstcase.problem.WorstCaseProblem`), :func:`resimulate` (the best signal through
the adaptive CVODES integrator), :func:`problem_bounds` (the floating-point analytic bounds of
linear loops, kept in ``bound_details``),
:func:`~workbench.worstcase.certify.dispatch.certify_bound` (the certified ``bound``) and
:func:`search_worst_case`, which puts them together into a
:class:`~workbench.results.record.Result`.

The reported ``found`` is the CVODES re-simulation's objective value. CVODES is restarted at every
jump of the piecewise-constant disturbance (:mod:`workbench.worstcase.search.resimulation`; one
output per grid cell), so its objective is evaluated on the cell-end times; ``resimulation`` gives
the fixed-step value on those same times and on the full output grid (``found_rk4``) beside it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.results.record import Result
from workbench.runtime.progress import Progress
from workbench.study.model import Study
from workbench.worstcase.certify.certificate import BoundCertificate
from workbench.worstcase.linear.bounds import linear_bounds, linearise
from workbench.worstcase.problem import (
    METHODS,
    Response,
    SearchOutcome,
    WorstCaseProblem,
    build_problem,
    validate,
)
from workbench.worstcase.search.global_search import global_search, random_search
from workbench.worstcase.search.ocp import solve_ocp
from workbench.worstcase.search.resimulation import cvodes_cells


def run_method(
    problem: WorstCaseProblem,
    method: str,
    *,
    budget: int,
    starts: int = 3,
    seed: int = 0,
    quiet: bool = False,
) -> SearchOutcome:
    """Run one search method on *problem* with *budget* simulations (progress on stderr)."""
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not isinstance(budget, int) or budget < 1:
        raise ParameterError(f"budget must be an integer >= 1, got {budget!r}")
    label = f"worstcase {method} {problem.controller}/{problem.objective}"
    with Progress(label, total=budget, quiet=quiet) as progress:
        if method == "ocp":
            return solve_ocp(problem, budget=budget, starts=starts, seed=seed, progress=progress)
        if method == "global":
            return global_search(problem, budget=budget, seed=seed, progress=progress)
        return random_search(problem, budget=budget, seed=seed, progress=progress)


def _cell_problem(problem: WorstCaseProblem) -> WorstCaseProblem:
    """The same problem with one output per grid cell (for values on the cell-end times)."""
    from dataclasses import replace

    return replace(problem, dt=problem.grid, extra={**problem.extra, "cells": True})


def resimulate(problem: WorstCaseProblem, d: np.ndarray) -> dict[str, Any]:
    """Objective of *d* re-simulated by CVODES, beside the fixed-step values.

    Returns
    -------
    dict
        ``integrator``, ``value`` (CVODES, on the cell-end times), ``rk4_same_times``,
        ``rk4_full`` (every output step), ``rel_diff`` (CVODES vs RK4 on the same times) and the
        CVODES response ``y`` (not JSON; removed by :func:`search_worst_case`).
    """
    cells = _cell_problem(problem)
    x, y = cvodes_cells(problem.loop, d, grid=problem.grid)
    t_cells = (np.arange(problem.n_cells) + 1) * problem.grid
    cv = Response(t_cells, y, x[:, -1].copy())
    rk = problem.simulate(d)
    k = problem.steps_per_cell
    rk_cells = Response(t_cells, rk.y[k - 1 :: k], rk.x_final)
    value = cells.value(cv)
    same = cells.value(rk_cells)
    return {
        "integrator": "cvodes",
        "output_step_s": problem.grid,
        "value": value,
        "rk4_same_times": same,
        "rk4_full": problem.value(rk),
        "rel_diff": abs(value - same) / max(abs(same), 1e-300),
        "y": cv.y,
        "t": t_cells,
        "rk4": rk,
    }


#: The reason of the (absent) certified bound of a search stopped by Ctrl-C.
INTERRUPTED = (
    "not computed: the search was interrupted (Ctrl-C), and the command ends with what it "
    "found; run it again to certify a bound"
)


def problem_bounds(problem: WorstCaseProblem) -> dict[str, Any] | None:
    """Analytic bounds (see :mod:`workbench.worstcase.linear.bounds`) if the loop is linear, else
    None."""
    lin = linearise(problem.loop)
    if lin is None:
        return None
    return linear_bounds(
        lin,
        dbar=problem.dbar,
        horizon=problem.horizon,
        grid=problem.grid,
        energy_bound=problem.energy_bound,
    )


def _setup(problem: WorstCaseProblem) -> dict[str, Any]:
    """The loop's setup, as ``simulate`` prints it, with the control on from t = 0."""
    setup = {k: (dict(v) if isinstance(v, dict) else v) for k, v in problem.loop.setup.items()}
    if isinstance(setup.get("controller"), dict):
        setup["controller"]["control_on_s"] = 0.0
    return setup


def summarise(
    problem: WorstCaseProblem,
    outcome: SearchOutcome,
    *,
    check: dict[str, Any] | None,
    bounds: dict[str, Any] | None,
    certificate: BoundCertificate | None = None,
) -> dict[str, Any]:
    """The JSON data of one search (DESIGN.md's ``worstcase`` document).

    ``bound`` is the certificate's (certified) bound or None; ``bound_details`` is
    :meth:`BoundCertificate.to_dict` plus the floating-point values of *bounds* (``peak_grid``,
    ``energy``, ``hinf``, ...) under their old names.
    """
    if certificate is None:
        certificate = BoundCertificate.none("none", "no certified bound was computed")
    bound = certificate.bound if certificate.certified else None
    found = check["value"] if check is not None else outcome.best_value
    details = certificate.to_dict()
    if bounds is not None:
        extra = {k: v for k, v in bounds.items() if k != "worst_sign"}
        details["float_bounds"] = extra
        details.update({k: v for k, v in extra.items() if k not in details})
    data: dict[str, Any] = {
        "controller": problem.controller,
        "objective": problem.objective,
        "plant": problem.plant_name,
        "dbar": problem.dbar,
        "horizon_s": problem.horizon,
        "grid_s": problem.grid,
        "grid_method": problem.grid_method,
        "dt_s": problem.dt,
        "window_start_s": problem.window_start,
        "rate_bound": problem.rate_bound,
        "energy_bound": problem.energy_bound,
        "found": found,
        "found_rk4": outcome.best_value,
        "bound": bound,
        "fraction_of_bound": (found / bound) if bound else None,
        "bound_details": details,
        "method": outcome.method,
        "simulations": outcome.simulations,
        "gradients": outcome.gradients,
        "wall_s": outcome.wall_s,
        "interrupted": outcome.interrupted,
        "details": outcome.details,
        "setup": _setup(problem),
    }
    if problem.objective == "drift" and problem.theta_star is not None:
        theta0 = np.asarray(problem.loop.x0, float)[list(problem.theta_index)]
        data["drift_reference"] = problem.drift_from
        data["drift_at_rest"] = float(np.linalg.norm(theta0 - problem.theta_star))
    if check is not None:
        data["resimulation"] = {k: v for k, v in check.items() if k not in ("y", "t", "rk4")}
    return data


def search_worst_case(
    *,
    study: Study,
    controller: str,
    objective: str = "peak",
    method: str = "ocp",
    budget: int | None = None,
    plant: str | None = None,
    dbar: float | None = None,
    drift_from: str = "theta_star",
    certify: Callable[[WorstCaseProblem], BoundCertificate] | None = None,
    for_all_t: bool = False,
) -> Result:
    """Search, re-simulate with CVODES and bound: the ``worstcase`` Result (with its arrays).

    ``drift_from`` (objective ``drift`` only) measures the drift from ``theta_star`` or from
    ``theta0``. *certify* computes the problem's certificate (default
    :func:`~workbench.worstcase.certify.dispatch.certify_bound`); ``workbench run`` passes one
    that computes each certificate once per run (:mod:`workbench.pipeline.shared`). With
    *for_all_t*, ``bound_details.for_all_t`` also holds the certified bound of
    ``sup_{t >= 0}`` (``bound``, ``certified``, ``method``, ``reason``): the linear and
    ``fixed_smc`` loops get one, the adaptive loops the reason why not.

    A KeyboardInterrupt during the search keeps the best signal so far (``interrupted: true``)
    and computes no certificate: ``bound`` is None with the reason :data:`INTERRUPTED`.
    """
    w = study.worstcase
    budget = w.budget if budget is None else budget
    validate(
        controller=controller,
        objective=objective,
        dbar=w.dbar if dbar is None else dbar,
        horizon=w.horizon,
        grid=w.grid,
        dt=study.simulation.dt,
        method=method,
        budget=budget,
    )
    problem = build_problem(
        study,
        controller=controller,
        objective=objective,
        plant=plant,
        dbar=dbar,
        drift_from=drift_from,
    )
    outcome = run_method(problem, method, budget=budget, starts=w.starts)
    check = resimulate(problem, outcome.best_d) if outcome.best_d is not None else None
    bounds = problem_bounds(problem)
    if certify is None:
        from workbench.worstcase.certify.dispatch import certify_bound

        certify = certify_bound
    # after a Ctrl-C the command ends with what it found: no certificate is started (seconds
    # to a minute of work that nobody asked to wait for)
    stopped = BoundCertificate.none("none", INTERRUPTED) if outcome.interrupted else None
    certificate = stopped or certify(problem)
    data = summarise(problem, outcome, check=check, bounds=bounds, certificate=certificate)
    if for_all_t:
        from workbench.worstcase.certify.dispatch import certify_bound

        forever = stopped or certify_bound(problem, for_all_t=True)
        data["bound_details"]["for_all_t"] = {
            "bound": forever.bound if forever.certified else None,
            "certified": forever.certified,
            "method": forever.method,
            "reason": forever.reason,
            "finite_horizon_s": forever.details.get("finite_horizon_s"),
        }
    rk = check["rk4"] if check is not None else problem.simulate(outcome.best_d)
    arrays = {
        "d_cells": outcome.best_d,
        "t_cells": problem.cell_times,
        "t": rk.t,
        "y": rk.y,
        "history": np.asarray(outcome.history, float),
    }
    if check is not None:
        arrays["t_cvodes"], arrays["y_cvodes"] = check["t"], check["y"]
    if bounds is not None:
        arrays["d_bound_signal"] = problem.dbar * bounds["worst_sign"]
    for key, value in certificate.arrays.items():
        name = "".join(ch if ch.isalnum() else "_" for ch in key)
        arrays[f"certificate_{name}"] = np.asarray(value)
    return Result.create(
        "worstcase", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )
