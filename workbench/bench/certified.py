"""``workbench bench --only certified_bounds``: search plus certified bound per controller.

Paper study, ``dbar = 1``, horizon 20 s, design plant, objective ``peak``. For each case the
gradient search (study budget) is re-simulated by CVODES (``found``, as ``workbench worstcase``
reports it) and bounded by :func:`~workbench.worstcase.certify.dispatch.certify_bound`:

``fixed``                 target: bound equal to the exact l1 norm to 1e-6 relative (the width
                          of the validated enclosure), certified
``fixed_smc`` eta 0.5, 4  target: found / bound >= 0.95
``mrac``, ``mrac_smc``    eta 0.5, once an adaptive bound exists (target >= 0.5)
``..._truth``             ``fixed_smc``, ``mrac`` and ``mrac_smc`` at eta 0.5 on the converged
                          three-mode truth plant (target >= 0.95; ``worstcase.grid = "auto"``
                          searches them on 1 ms, from their 117.7 rad/s mode)

and search plus bound <= 30 s per case. The peer is the floating-point l1 integral of the fixed
loop (:func:`~workbench.worstcase.linear.bounds.l1_continuous`): ``ratio`` is its time over the
validated bound's, the price of validation.
"""

from __future__ import annotations

import time
from typing import Any

from workbench.study.model import Study, load_study, with_overrides
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.linear.bounds import l1_continuous, linearise
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.driver import resimulate, run_method

CASES = (
    ("fixed", None, "design"),
    ("fixed_smc", 0.5, "design"),
    ("fixed_smc", 4.0, "design"),
    ("mrac", 0.5, "design"),
    ("mrac_smc", 0.5, "design"),
    ("fixed_smc", 0.5, "truth"),
    ("mrac", 0.5, "truth"),
    ("mrac_smc", 0.5, "truth"),
)
TARGETS = {"fixed": None, "fixed_smc": 0.95, "mrac": 0.5, "mrac_smc": 0.5}
TRUTH_TARGET = 0.95


def _case(study: Study, controller: str, eta: float | None, plant: str) -> dict[str, Any]:
    st = with_overrides(study, {"smc.eta": eta}) if eta is not None else study
    w = st.worstcase
    t0 = time.perf_counter()
    problem = build_problem(
        st, controller=controller, objective="peak", plant=plant, dbar=1.0, horizon=20.0
    )
    outcome = run_method(problem, "ocp", budget=w.budget, starts=w.starts, quiet=True)
    found = resimulate(problem, outcome.best_d)["value"] if outcome.best_d is not None else None
    search_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    cert = certify_bound(problem)
    bound_s = time.perf_counter() - t1
    bound = cert.bound if cert.certified else None
    frac = found / bound if (bound and found is not None) else None
    target = TARGETS[controller] if plant == "design" else TRUTH_TARGET
    out: dict[str, Any] = {
        "controller": controller,
        "eta": eta,
        "plant": plant,
        "grid_s": problem.grid,
        "found": found,
        "bound": bound,
        "fraction": frac,
        "certified": cert.certified,
        "method": cert.method,
        "reason": cert.reason,
        "candidates": cert.candidates,
        "search_s": search_s,
        "bound_s": bound_s,
        "total_s": search_s + bound_s,
        "passed_time": search_s + bound_s <= 30.0,
    }
    if target is not None:
        out["target_fraction"] = target
        out["passed"] = bool(frac is not None and frac >= target and out["passed_time"])
    if controller == "fixed" and bound is not None:
        lower = cert.details.get("l1_lower", {}).get("yd")
        lin = linearise(problem.loop)
        assert lin is not None
        t2 = time.perf_counter()
        exact_float = l1_continuous(lin, horizon=problem.horizon)
        out["peer_s"] = time.perf_counter() - t2
        out["l1_float"] = exact_float
        out["l1_lower"] = lower
        out["enclosure_rel_width"] = (bound - lower) / bound if lower is not None else None
        out["rel_diff_to_float_l1"] = abs(bound - exact_float) / exact_float
        out["passed"] = bool(
            cert.certified
            and out["enclosure_rel_width"] is not None
            and out["enclosure_rel_width"] <= 1e-6
            and out["passed_time"]
        )
    return out


def certified_bounds(study: Study | None = None) -> dict[str, Any]:
    """Every case of :data:`CASES` (see the module docstring); timings include JIT builds."""
    study = study or load_study()
    cases = {
        f"{c}"
        + (f"_eta{eta:g}" if c != "fixed" else "")
        + ("" if plant == "design" else f"_{plant}"): _case(study, c, eta, plant)
        for c, eta, plant in CASES
    }
    fixed = cases["fixed"]
    return {
        "workbench_s": fixed["bound_s"],
        "peer": "floating-point l1 integral of the fixed loop (bounds.l1_continuous)",
        "peer_s": fixed.get("peer_s"),
        "ratio": (fixed["peer_s"] / fixed["bound_s"]) if fixed.get("peer_s") else None,
        "cases": cases,
        "note": "wall seconds on a shared machine; the search includes building its simulator",
    }
