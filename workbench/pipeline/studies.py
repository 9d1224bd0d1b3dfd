"""Worst-case studies for the report: MRAC against MRAC + SMC, design against truth, drift.

:func:`worstcase_studies` runs three small studies with the gradient method (a few sign-of-
gradient iterations each, so that the whole set stays within seconds on the paper study):

``cross``     the worst peak disturbance of ``mrac`` and of ``mrac_smc``, each applied to both
              controllers: does the sliding-mode compensator still help against a worst case,
              its own and the other's? Repeated (``scenario_etas``) for the other SMC gains the
              study's scenarios use (the paper's eta = 2 and 4), each against its own worst case
              and against MRAC's.
``plants``    the worst peak disturbance of ``mrac_smc`` on the design and on the truth plant,
              each applied to the truth plant, with the share of the disturbance's power above
              the frequency midway (geometric mean) between the first two natural frequencies and
              the share of the truth output carried by the modes the design model leaves out.
``drift``     the smallest ``dbar`` at which the worst disturbance moves the estimates of
              ``mrac`` by more than ``worstcase.drift_bound`` over the horizon, by bisection.
              The drift is measured from ``theta(0)``: the paper's ``theta(0)`` lies far from
              the design plant's ``theta*`` (so ``||theta(T) - theta*||`` is dominated by the
              initial mismatch, which is reported too).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from workbench.control.loop import build_closed_loop
from workbench.plant.from_study import plant_for
from workbench.results.record import Result
from workbench.study.model import Study
from workbench.worstcase.problem import WorstCaseProblem, build_problem
from workbench.worstcase.search.ocp import solve_ocp


def _peak(problem: WorstCaseProblem, d: np.ndarray) -> float:
    return problem.value(problem.simulate(d))


def high_frequency_share(problem: WorstCaseProblem, d: np.ndarray, split_hz: float) -> float:
    """Share of the power of the cell signal *d* at frequencies above *split_hz*."""
    spectrum = np.abs(np.fft.rfft(np.asarray(d, float))) ** 2
    freqs = np.fft.rfftfreq(d.size, problem.grid)
    total = float(spectrum[1:].sum())
    return float(spectrum[freqs > split_hz].sum() / total) if total > 0 else 0.0


def cross_study(study: Study, *, budget: int) -> dict[str, Any]:
    """Worst peaks of mrac and mrac_smc, each under its own and the other's worst signal."""
    problems = {c: build_problem(study, controller=c) for c in ("mrac", "mrac_smc")}
    worst = {c: solve_ocp(p, budget=budget, starts=1).best_d for c, p in problems.items()}
    table = {
        f"{sig}_signal": {c: _peak(p, worst[sig]) for c, p in problems.items()} for sig in worst
    }
    own_mrac, own_smc = table["mrac_signal"]["mrac"], table["mrac_smc_signal"]["mrac_smc"]
    by_eta = []
    for eta in sorted({study.eta_for(name) for name in study.scenarios} - {study.smc.eta}):
        loop = build_closed_loop(
            study, controller="mrac_smc", plant=plant_for(study, study.worstcase.plant), eta=eta
        )
        # compiled as the study says (simulation.jit): at eta 2 and 4 the search takes 1.5 to
        # 1.8 s of CPU with the compiler's, against 3.1 to 3.9 s in CasADi's virtual machine,
        # for the same peaks bit for bit
        p = build_problem(study, controller="mrac_smc", loop=loop)
        own = solve_ocp(p, budget=budget, starts=1).best_value
        by_eta.append({"eta": eta, "own_worst": own, "mrac_worst": _peak(p, worst["mrac"])})
    return {
        "peaks": table,
        "eta": problems["mrac_smc"].loop.setup["controller"]["smc"]["eta"],
        "smc_helps_against_own_worst": own_smc < own_mrac,
        "smc_helps_against_mrac_worst": table["mrac_signal"]["mrac_smc"] < own_mrac,
        "smc_reduction_own": 1 - own_smc / own_mrac,
        "smc_reduction_mrac_worst": 1 - table["mrac_signal"]["mrac_smc"] / own_mrac,
        "scenario_etas": by_eta,
        "signals": worst,
    }


def plant_study(study: Study, *, budget: int) -> dict[str, Any]:
    """Worst cases on the design and on the truth plant, both judged on the truth plant."""
    design = build_problem(study, controller="mrac_smc", plant="design")
    truth = build_problem(study, controller="mrac_smc", plant="truth")
    d_design = solve_ocp(design, budget=budget, starts=1).best_d
    d_truth = solve_ocp(truth, budget=budget, starts=1).best_d
    freqs = truth.natural_frequencies_hz
    split = math.sqrt(freqs[0] * freqs[1]) if len(freqs) > 1 else 0.5 / truth.grid
    plant = truth.loop.plant
    modelled = 2 * study.plant.design_modes
    c = np.asarray(plant.C, float).ravel()

    def unmodelled_share(d: np.ndarray) -> float:
        x = truth.states(d)[: plant.n_states]
        y_all = c @ x
        y_rest = c[modelled:] @ x[modelled:]
        return float(np.sqrt(np.mean(y_rest**2) / max(np.mean(y_all**2), 1e-300)))

    return {
        "controller": "mrac_smc",
        "split_hz": split,
        "design_worst_on_design": _peak(design, d_design),
        "design_worst_on_truth": _peak(truth, d_design),
        "truth_worst_on_truth": _peak(truth, d_truth),
        "high_frequency_share": {
            "design_worst": high_frequency_share(truth, d_design, split),
            "truth_worst": high_frequency_share(truth, d_truth, split),
        },
        "unmodelled_output_share": {
            "design_worst": unmodelled_share(d_design),
            "truth_worst": unmodelled_share(d_truth),
        },
    }


def drift_study(
    study: Study, *, budget: int, iterations: int = 6, controller: str = "mrac"
) -> dict[str, Any]:
    """Smallest dbar whose worst disturbance moves theta by more than ``drift_bound``."""
    bound = study.worstcase.drift_bound
    base = build_problem(study, controller=controller, objective="drift", drift_from="theta0")
    star = build_problem(study, controller=controller, objective="drift")
    theta0 = np.asarray(base.loop.x0, float)[list(base.theta_index)]
    assert star.theta_star is not None
    evaluations: list[dict[str, float]] = []

    def drift(dbar: float) -> float:
        value = solve_ocp(base.with_dbar(dbar), budget=budget, starts=1).best_value
        evaluations.append({"dbar": dbar, "drift": value})
        return value

    lo, hi = 0.0, float(study.worstcase.dbar)
    while drift(hi) <= bound and hi < 1e3 * study.worstcase.dbar:
        lo, hi = hi, 4.0 * hi
    found = evaluations[-1]["drift"] > bound
    if found:
        for _ in range(iterations):
            mid = 0.5 * (lo + hi)
            if drift(mid) > bound:
                hi = mid
            else:
                lo = mid
    return {
        "controller": controller,
        "drift_bound": bound,
        "measured_from": "theta(0)",
        "threshold_dbar": hi if found else None,
        "bracket": [lo, hi],
        "evaluations": evaluations,
        "initial_distance_to_theta_star": float(np.linalg.norm(theta0 - star.theta_star)),
        "theta_star": star.theta_star.tolist(),
    }


def worstcase_studies(study: Study, *, budget: int = 6) -> Result:
    """Run :func:`cross_study`, :func:`plant_study` and :func:`drift_study` into one Result.

    Parameters
    ----------
    study : Study
    budget : int
        Simulations per search (each a sign-of-gradient step of the gradient method).

    Returns
    -------
    Result
        ``kind = "worstcase_studies"``; data ``cross``, ``plants``, ``drift``, ``wall_s``;
        arrays: the worst signals of the cross study (``d_mrac``, ``d_mrac_smc``).
    """
    t0 = time.perf_counter()
    cross = cross_study(study, budget=budget)
    signals = cross.pop("signals")
    plants = plant_study(study, budget=budget)
    drift = drift_study(study, budget=max(2, budget // 2))
    data = {
        "dbar": study.worstcase.dbar,
        "horizon_s": study.worstcase.horizon,
        "cross": cross,
        "plants": plants,
        "drift": drift,
        "wall_s": time.perf_counter() - t0,
    }
    arrays = {f"d_{c}": d for c, d in signals.items()}
    return Result.create(
        "worstcase_studies", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )
