"""The report's worst-case brackets: found <= worst <= certified bound, for every controller.

:func:`bound_brackets` (a ``workbench run`` step) searches each controller of
:data:`~workbench.control.loop.CONTROLLERS` with a short gradient search (objective ``peak``, the
study's plant, ``dbar`` and horizon), certifies its bound
(:func:`~workbench.worstcase.certify.dispatch.certify_bound`), and traces the *certified region*:
the certified bound against ``dbar`` (:data:`REGION_DBARS`), ``None`` where certification stops.
Methods without a cheap sweep (the adaptive bounds, 10-40 s each) are certified afresh only at
the study's ``worstcase.region_certified`` (by default :data:`COSTLY_DBARS`); the other points
are ``skipped``. Within ``workbench run`` these certificates
go through :func:`~workbench.pipeline.shared.certify_shared`: the one at the study's ``dbar`` that
``worstcase-mrac_smc`` also computes is computed once, and while that step is computing it, this one
certifies the other ``dbar`` first instead of waiting.

The region reuses the validated work across ``dbar``: a linear bound is ``dbar`` times one validated
l1 norm; the small gain of ``fixed_smc`` validates the transformed loop's norms for a few factors
``c`` once (:data:`REGION_C` and the certificate's own) and closes the fixed point per ``dbar``.
Every point is re-checked (:func:`~workbench.worstcase.certify.linear.recheck_linear`,
:func:`~workbench.worstcase.certify.fixed_smc.small_gain.recheck_small_gain`) before it counts.

Beside the certified bound the region carries the *found* worst case at every ``dbar`` of the grid
(:func:`found_region`, a lower bound: a disturbance that reaches it) and the first ``dbar`` where
the search finds the loop diverging (a non-finite peak, or one :data:`GROWTH` times above the
linear scaling of the study's own found peak); the grid is not searched past it. The gap between
the certified bound and the found worst, and the ``dbar`` span between the last certified point
and the divergence, are what a better certificate shrinks. On the linear loops the found worst at
another ``dbar`` is the study's found worst scaled by ``dbar`` (the loop starts at rest, so the
scaled signal reaches exactly the scaled peak); the others are searched afresh with a short
budget (:data:`REGION_BUDGET`).

In ``workbench run`` the adaptive certificates this step needs
(:func:`~workbench.pipeline.certificates.costly_points`) are each computed by a step of their own
(:func:`~workbench.pipeline.certificates.certificate_step`) that runs before it, side by side with
the others, and this step reads them back from the run's shared folder; it computes the same
result alone.

The claim "the compensator lowers the worst case" is *certified* when the certified bound of
``mrac_smc`` is below the worst case found for ``mrac`` (a value ``mrac`` does reach).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from workbench.control.loop import ADAPTIVE_CONTROLLERS, CONTROLLERS
from workbench.pipeline.certificates import COSTLY_DBARS
from workbench.pipeline.shared import certify_shared, try_certify_shared
from workbench.results.record import Result
from workbench.study.model import Study
from workbench.study.sections.runs import REGION_DBARS
from workbench.worstcase.certify.certificate import BoundCertificate
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import WorstCaseProblem, build_problem
from workbench.worstcase.search.driver import run_method

REGION_C = (0.0, 0.7, 1.0)
SKIPPED = -1.0  # marks a dbar not computed, turned into status "skipped"
#: Simulations of the short search for the found worst at each dbar of the region.
REGION_BUDGET = 2
#: A found peak this many times above the linear scaling of the study's found peak counts as
#: divergence (unbounded growth), like a non-finite one.
GROWTH = 1e3


def found_region(
    problem: WorstCaseProblem, found: float, *, budget: int = REGION_BUDGET
) -> tuple[list[float | None], float | None]:
    """The found worst at each of :data:`REGION_DBARS` and the first dbar where it diverges.

    *found* is the worst found at the problem's own ``dbar`` (reused there). Linear loops scale
    it (module docstring); other loops are searched at each ``dbar`` with *budget*
    simulations. Returns ``(values, diverged_dbar)``: ``None`` at and past the divergence.
    """
    linear = problem.controller not in ADAPTIVE_CONTROLLERS and (
        getattr(problem.loop, "compensator", None) is None
    )
    values: list[float | None] = []
    diverged: float | None = None
    for dbar in REGION_DBARS:
        if diverged is not None:
            values.append(None)
            continue
        if dbar == problem.dbar:
            value = found
        elif linear:
            value = found * dbar / problem.dbar
        else:
            value = run_method(
                problem.with_dbar(dbar), "ocp", budget=budget, starts=1, quiet=True
            ).best_value
        scaled = abs(found) * dbar / problem.dbar
        if not np.isfinite(value) or value > GROWTH * max(scaled, 1e-300):
            diverged = dbar
            values.append(None)
            continue
        values.append(float(value))
    return values, diverged


def _region_linear(problem: WorstCaseProblem, cert: BoundCertificate) -> list[float | None]:
    from flint import arb

    from workbench.worstcase.certify.linear import recheck_linear
    from workbench.worstcase.validated.l1 import float_up

    claim = float(cert.details["l1"]["yd"])
    out: list[float | None] = []
    for dbar in REGION_DBARS:
        bound = float_up(arb(dbar) * arb(claim))
        scaled = replace(cert, bound=bound, details={**cert.details, "dbar": dbar})
        # the norm claim was validated for this loop; re-check the arithmetic at this dbar
        norm = _validated(cert)
        ok = recheck_linear(scaled, problem.with_dbar(dbar), norms=norm).ok
        out.append(bound if ok else None)
    return out


def _validated(cert: BoundCertificate) -> dict[str, Any]:
    from workbench.worstcase.validated.l1 import L1Bound

    return {
        key: L1Bound(upper=value, lower=cert.details.get("l1_lower", {}).get(key), certified=True)
        for key, value in cert.details["l1"].items()
    }


def _region_small_gain(problem: WorstCaseProblem, cert: BoundCertificate) -> list[float | None]:
    import math

    from flint import arb

    from workbench.worstcase.certify.certificate import Failed
    from workbench.worstcase.certify.fixed_smc.small_gain import (
        SMC_ASSUMPTIONS,
        fixed_point,
        recheck_small_gain,
        sector_c,
        transformed,
        unique_norms,
    )
    from workbench.worstcase.certify.linear import loop_model
    from workbench.worstcase.certify.sector import rho_ball
    from workbench.worstcase.validated.l1 import float_up, l1_upper

    model = loop_model(problem.loop, inputs=("d", "v"), outputs=("y", "s"))
    if isinstance(model, Failed):
        return [None] * len(REGION_DBARS)
    smc = problem.loop.setup["controller"]["smc"]
    eta, a = float(smc["eta"]), float(smc["a"])
    arrays = {"A": model.A, "B": model.B, "C": model.C, "D": model.D}
    norms = {
        c: unique_norms(
            transformed(model, c, eta * a), lambda ch: l1_upper(*ch, horizon=problem.horizon)
        )
        for c in REGION_C
        if c != cert.details["c"]
    }
    norms[float(cert.details["c"])] = _validated(cert)  # the certificate's own, validated
    out: list[float | None] = []
    for dbar in REGION_DBARS:
        best: float | None = None
        for c, n in norms.items():
            if any(v.upper is None for v in n.values()):
                continue
            claims = {k: float(v.upper) for k, v in n.items() if v.upper is not None}
            S, _ = fixed_point(claims, dbar, c, eta, a)
            if S is None:
                continue
            S_bar = math.nextafter(S * (1 + 1e-9), math.inf)
            rho = rho_ball(arb(S_bar), sector_c(c, eta, a), eta, a)
            bound = float_up(arb(dbar) * arb(claims["yd"]) + rho * arb(claims["yr"]))
            cert = BoundCertificate(
                bound=bound,
                certified=False,
                method="small-gain",
                assumptions=SMC_ASSUMPTIONS,
                arrays=arrays,
                details={"l1": claims, "c": c, "S_bar": S_bar, "eta": eta, "a": a, "dbar": dbar},
            )
            ok = recheck_small_gain(cert, problem.with_dbar(dbar), norms=n).ok
            if ok and (best is None or bound < best):
                best = bound
        out.append(best)
    return out


def certified_region(
    problem: WorstCaseProblem,
    cert: BoundCertificate,
    study_hash: str | None = None,
    *,
    costly: tuple[float, ...] = COSTLY_DBARS,
) -> list[float | None]:
    """Certified bound at each of :data:`REGION_DBARS` (None where there is none); a method
    without a cheap sweep is certified afresh only at the dbar values of *costly*.

    With *study_hash* (the study *problem* was built from), a costly certificate computed
    afresh is shared with the other steps of a running ``workbench run``
    (:func:`~workbench.pipeline.shared.certify_shared`).
    """
    if not cert.certified:
        return [None] * len(REGION_DBARS)
    if cert.method == "validated-l1":
        return _region_linear(problem, cert)
    if cert.method == "small-gain":
        return _region_small_gain(problem, cert)
    out: list[float | None] = []
    for dbar in REGION_DBARS:  # any other method: certified afresh at a few dbar (costly)
        if dbar not in costly:
            out.append(SKIPPED)
            continue
        if dbar == problem.dbar:
            c = cert
        elif study_hash is None:
            c = certify_bound(problem.with_dbar(dbar))
        else:
            c = certify_shared(study_hash, problem.with_dbar(dbar))
        out.append(c.bound if c.certified else None)
    return out


def region_status(region: list[float | None]) -> list[str]:
    """``certified``, ``none`` (no certified bound) or ``skipped`` (not computed) per dbar."""
    return ["skipped" if v == SKIPPED else ("none" if v is None else "certified") for v in region]


def bound_brackets(study: Study, *, budget: int = 8) -> Result:
    """Search, certify and trace the certified region for every controller (see module doc).

    Returns
    -------
    Result
        ``kind = "worstcase_bounds"``; data ``controllers`` (per controller ``found``,
        ``bound``, ``fraction_of_bound``, ``certified``, ``method``, ``reason``, ``candidates``,
        ``region`` (bound or None per dbar), ``region_status`` (``certified``, ``none``,
        ``skipped``), ``region_found`` (the found worst per dbar, None at and past a
        divergence), ``diverged_dbar`` (the first dbar where the search diverges, or None)),
        ``region_dbar``, ``claim`` (the compensator claim), ``dbar``,
        ``horizon_s``, ``wall_s``.
    """
    t0 = time.perf_counter()
    rows: dict[str, Any] = {}
    for controller in CONTROLLERS:
        t1 = time.perf_counter()
        problem = build_problem(study, controller=controller, objective="peak")
        outcome = run_method(problem, "ocp", budget=budget, starts=1, quiet=True)
        # worstcase-<controller> certifies the same problem: computed once per run
        cert = try_certify_shared(study.hash, problem)
        if cert is None:  # that step is computing it now: certify the region's other dbar first
            if controller in ADAPTIVE_CONTROLLERS:
                for dbar in study.worstcase.region_certified:
                    if dbar != problem.dbar:
                        certify_shared(study.hash, problem.with_dbar(dbar))
            cert = certify_shared(study.hash, problem)
        bound = cert.bound if cert.certified else None
        rows[controller] = {
            "found": outcome.best_value,
            "bound": bound,
            "fraction_of_bound": outcome.best_value / bound if bound else None,
            "certified": cert.certified,
            "method": cert.method,
            "reason": cert.reason,
            "candidates": cert.candidates,
            "wall_s": time.perf_counter() - t1,
        }
        region = certified_region(
            problem, cert, study.hash, costly=study.worstcase.region_certified
        )
        rows[controller]["region_status"] = region_status(region)
        rows[controller]["region"] = [None if v == SKIPPED else v for v in region]
        found_at, diverged = found_region(problem, outcome.best_value)
        rows[controller]["region_found"] = found_at
        rows[controller]["diverged_dbar"] = diverged
        rows[controller]["wall_s"] = time.perf_counter() - t1
    smc_bound, mrac_found = rows["mrac_smc"]["bound"], rows["mrac"]["found"]
    claim = {
        "statement": "the sliding-mode compensator lowers the worst case: the certified bound "
        "of mrac_smc is below the worst case found for mrac",
        "certified": bool(smc_bound is not None and smc_bound < mrac_found),
        "bound_mrac_smc": smc_bound,
        "found_mrac": mrac_found,
        "reason": None
        if smc_bound is not None
        else f"mrac_smc has no certified bound: {rows['mrac_smc']['reason']}",
    }
    data = {
        "controllers": rows,
        "region_dbar": list(REGION_DBARS),
        "claim": claim,
        "dbar": study.worstcase.dbar,
        "horizon_s": study.worstcase.horizon,
        "plant": study.worstcase.plant,
        "wall_s": time.perf_counter() - t0,
    }
    arrays = {
        "region_dbar": np.asarray(REGION_DBARS, float),
        **{
            f"region_{c}": np.array([np.nan if v is None else v for v in r["region"]], float)
            for c, r in rows.items()
        },
        **{
            f"region_found_{c}": np.array(
                [np.nan if v is None else v for v in r["region_found"]], float
            )
            for c, r in rows.items()
        },
    }
    return Result.create(
        "worstcase_bounds", data, study_name=study.name, study_hash=study.hash, arrays=arrays
    )
