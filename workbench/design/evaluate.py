r"""One candidate design, judged on the four counts of ``workbench design``.

For a design point (:mod:`workbench.design.space`) on a study:

1. the strict KYP margin of :math:`W_m(s)(s + p_0)`, proven over the rationals
   (:mod:`workbench.design.margin`); below ``design.kyp_margin_min`` the candidate is
   infeasible and nothing else is computed;
2. the control effort in Figs 2-6: the largest :math:`|u|` (``control_peak_v``, against
   ``design.control_peak_v``) and the RMS of :math:`u` over the samples of all the figures
   together (``control_rms``), for ``mrac_smc`` on each scenario's plant, through the compiled
   running-sum simulator (:func:`workbench.sim.integrators.rk4_summary_simulator`, the same RK4
   steps and samples as ``workbench simulate``);
3. the worst-case peak of ``mrac_smc`` at the study's ``dbar``: the certified bound from the
   certification dispatcher (:mod:`workbench.design.bound`), and the peak the gradient search
   finds (:func:`workbench.worstcase.search.driver.run_method`, method ``ocp``), a lower bound.

:func:`evaluate_task` is the picklable unit the executors run.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from workbench.design import bound as design_bound
from workbench.design.bound import certified_bound
from workbench.design.margin import design_margin
from workbench.design.space import apply
from workbench.study.model import Study

CONTROLLER = "mrac_smc"
SEARCH_BUDGET = 20  # simulations of each gradient search


def control_effort(study: Study) -> dict[str, Any]:
    """Largest ``|u|`` and the pooled RMS of ``u`` of ``mrac_smc`` over every scenario.

    The sample at ``t = 0`` counts, as in :func:`workbench.sim.scenario.metrics`. Loops are
    built and compiled once per ``(plant, eta)``.
    """
    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for
    from workbench.sim.integrators import rk4_summary_simulator
    from workbench.sim.signals import scenario_signals

    dt = study.simulation.dt
    loops: dict[tuple[str, float, int], Any] = {}
    per: dict[str, dict[str, float]] = {}
    sum_sq, samples, peak = 0.0, 0, 0.0
    for name, sc in study.scenarios.items():
        plant = plant_for(study, sc.plant)
        eta = study.eta_for(name)
        d, r, on = scenario_signals(study, name, plant)
        key = (sc.plant, eta, d.size)
        if key not in loops:
            loop = build_closed_loop(study, controller=CONTROLLER, plant=plant, eta=eta)
            sim = rk4_summary_simulator(loop, dt=dt, n_steps=d.size, jit=study.simulation.jit)
            loops[key] = (loop, sim)
        loop, sim = loops[key]
        _, acc = sim(loop.x0, d[None], r[None], on[None], np.ones((1, d.size)))
        acc = np.asarray(acc, float).ravel()
        u0 = float(loop.rhs(loop.x0, d[0], r[0], on[0])[2])
        s2 = float(acc[3]) + u0 * u0
        top = max(float(acc[4]), abs(u0))
        if not (math.isfinite(s2) and math.isfinite(top)):
            s2, top = math.inf, math.inf
        per[name] = {"control_peak_v": top, "control_rms": math.sqrt(s2 / (d.size + 1))}
        sum_sq += s2
        samples += d.size + 1
        peak = max(peak, top)
    return {
        "control_peak_v": peak,
        "control_rms": math.sqrt(sum_sq / samples) if samples else 0.0,
        "scenarios": per,
    }


def sign_signal(problem: Any) -> np.ndarray:
    """The worst grid signal of the loop linearised at rest, ``dbar sign h(T - t)``.

    At rest ``e1 = 0`` and ``phi = 0``, so the adaptive law's rate ``-Gamma e1 phi`` has a zero
    Jacobian and ``tanh(a s)`` has slope ``a``: the linearisation is the frozen-theta loop with
    the SMC's linear part. Its ``l1_grid`` sign signal maximises the linearised ``|y(T)|``; the
    gradient search starts its first ascent step from the same signal.
    """
    import casadi as ca

    from workbench.worstcase.linear.bounds import LinearLoop, l1_grid

    loop = problem.loop
    x = ca.MX.sym("x", loop.n_states)
    d = ca.MX.sym("d")
    out = loop.rhs(x=x, d=d, r=0.0, on=1.0)
    jac = ca.Function(
        "design_lin",
        [x, d],
        [ca.jacobian(out["xdot"], x), ca.jacobian(out["xdot"], d), ca.jacobian(out["y"], x)],
    )
    A, B, C = (np.array(v, float) for v in jac(loop.x0, 0.0))
    lin = LinearLoop(A=A, B=B.reshape(-1, 1), C=C.reshape(1, -1), D=0.0)
    _, sign = l1_grid(lin, horizon=problem.horizon, grid=problem.grid)
    return problem.project(problem.dbar * sign)


def worst_case(
    study: Study,
    *,
    budget: int,
    plant: Any | None = None,
    search: bool = False,
    certify: bool = False,
) -> dict[str, Any]:
    """Worst-case peak of ``mrac_smc`` at ``worstcase.dbar``: found, and certified.

    ``search``: the found peak from the gradient search
    (:func:`workbench.worstcase.search.driver.run_method`, ``ocp``, *budget* simulations, compiled);
    otherwise from one simulation of
    :func:`sign_signal` in CasADi's virtual machine (no compilation), a cheaper lower bound.
    ``certify``: also the certified bound (:func:`workbench.design.bound.certified_bound`).
    *plant* (a :class:`~workbench.plant.model.Plant`) replaces the study's worst-case plant.
    """
    from workbench.control.loop import build_closed_loop
    from workbench.worstcase.problem import build_problem
    from workbench.worstcase.search.driver import run_method

    loop = None
    if plant is not None:
        loop = build_closed_loop(study, controller=CONTROLLER, plant=plant)
    problem = build_problem(
        study, controller=CONTROLLER, objective="peak", loop=loop, jit=None if search else False
    )
    if search:
        outcome = run_method(problem, "ocp", budget=budget, starts=1, quiet=True)
        found, sims, how = float(outcome.best_value), outcome.simulations, "ocp"
    else:
        found = problem.value(problem.simulate(sign_signal(problem)))
        sims, how = 1, "linearised sign signal"
    out: dict[str, Any] = {
        "found": found if math.isfinite(found) else math.inf,
        "found_method": how,
        "simulations": sims,
        "certificate": None,
    }
    if certify:
        out["certificate"] = design_bound.to_dict(certified_bound(problem))
    return out


def evaluate(
    study: Study,
    values: dict[str, float] | None,
    *,
    budget: int,
    search: bool = False,
    certify: bool = False,
) -> dict[str, Any]:
    """Every figure of one candidate (``values``; None: the study's own design).

    Returns
    -------
    dict
        ``parameters``, ``kyp_margin`` (proven, or None), ``kyp`` (details), and, when the
        margin constraint holds (always for the study's own design), ``control_peak_v``,
        ``control_rms``, ``found``, ``bound`` (certified, or None) and ``bound_details``
        (with *certify*);
        ``violated``: names of the broken constraints.
    """
    from workbench.design.space import current

    t0 = time.perf_counter()
    cand = study if values is None else apply(study, values)
    params = current(study) if values is None else dict(values)
    margin = design_margin(cand.mrac)
    lim = study.design
    rec: dict[str, Any] = {
        "parameters": params,
        "kyp_margin": margin.margin,
        "kyp": margin.to_dict(),
        "control_peak_v": None,
        "control_rms": None,
        "found": None,
        "bound": None,
        "bound_details": None,
        "violated": [],
    }
    if margin.margin is None or margin.margin < lim.kyp_margin_min:
        rec["violated"].append("design.kyp_margin_min")
        shortfall = lim.kyp_margin_min - (margin.margin or 0.0)
        rec["violation"] = shortfall / lim.kyp_margin_min
        if values is not None:
            rec["wall_s"] = time.perf_counter() - t0
            return rec
    effort = control_effort(cand)
    rec["control_peak_v"] = effort["control_peak_v"]
    rec["control_rms"] = effort["control_rms"]
    rec["scenarios"] = effort["scenarios"]
    if not effort["control_peak_v"] <= lim.control_peak_v:
        rec["violated"].append("design.control_peak_v")
        excess = effort["control_peak_v"] / lim.control_peak_v - 1
        rec["violation"] = rec.get("violation", 0.0) + (excess if math.isfinite(excess) else 1e3)
    wc = worst_case(cand, budget=budget, search=search, certify=certify)
    rec["found"] = wc["found"]
    rec["found_method"] = wc["found_method"]
    if wc["certificate"] is not None:
        rec["bound"] = wc["certificate"]["bound"]
        rec["bound_details"] = wc["certificate"]
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def evaluate_task(
    task: tuple[Study, dict[str, float] | None, int, bool, bool],
) -> dict[str, Any]:
    """Picklable unit for :func:`workbench.runtime.executors.run_tasks`.

    ``(study, values, budget, search, certify)``, as for :func:`evaluate`.
    """
    study, values, budget, search, certify = task
    return evaluate(study, values, budget=budget, search=search, certify=certify)


def certify_task(task: tuple[Study, dict[str, float] | None, bool]) -> dict[str, Any]:
    """Picklable unit: the certified bound of one design point (None: the study's own).

    ``(study, values, search)``; with *search* also the gradient search's found peak
    (``found``, ``found_method``), else ``found`` is None.
    """
    study, values, search = task
    cand = study if values is None else apply(study, values)
    wc = worst_case(cand, budget=SEARCH_BUDGET, search=search, certify=True)
    return {
        "certificate": wc["certificate"],
        "found": wc["found"] if search else None,
        "found_method": wc["found_method"] if search else None,
    }
