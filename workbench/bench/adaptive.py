"""``workbench bench --only adaptive_certificates``: seconds per adaptive certificate, cold and
cached, against the 30 s per-certificate target.

The default study's adaptive loops (``mrac``, ``mrac_smc``) at the ``dbar`` values a run
certifies afresh (the study's ``worstcase.region_certified``), each through
:func:`~workbench.pipeline.shared.certify_shared` in a new, empty certificate cache: ``cold_s``
computes and stores the certificate, ``cached_s`` reads it back (verified), and the two must be
the identical certificate (the same bytes as a pickle round trip of the computed one).
``ratio`` is the 30 s target over the slowest cold certificate (above 1 meets it). For every
certified point the exact matrix re-check (the dissipation inequalities,
:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate`) is timed on python-flint
rationals and on :mod:`fractions` (:func:`check_rate_fractions`, the same inequalities by
symmetric elimination over Fractions); both verdicts must agree.
"""

from __future__ import annotations

import os
import pickle
import tempfile
import time
from fractions import Fraction
from typing import Any

import numpy as np

TARGET_S = 30.0


def check_rate_fractions(
    model: Any,
    phi: str,
    sign: int,
    P: np.ndarray,
    lam: np.ndarray,
    nu: np.ndarray,
    PL: np.ndarray,
    horizon: float,
) -> bool:
    """:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate` over Fractions.

    Object arrays of :class:`~fractions.Fraction` and the symmetric elimination of
    :mod:`workbench.verify.exact` on Fraction rows: a second computation of the same verdict.
    """
    from workbench.verify.exact import _eliminate
    from workbench.worstcase.certify.adaptive.dissipation import quadratic_form
    from workbench.worstcase.certify.adaptive.model import qarray

    def sym(M: np.ndarray) -> np.ndarray:
        return (M + M.T) * Fraction(1, 2)

    def verdict(M: np.ndarray) -> str:
        return _eliminate([list(row) for row in M])

    A, B = model.A, model.B
    n, m = A.shape[0], B.shape[1]
    P, lam, nu = np.asarray(P, float), np.asarray(lam, float), np.asarray(nu, float)
    N = lam.shape[0]
    if P.shape != (N + 1, n, n) or nu.shape != (N + 1,) or lam.shape != (N, m):
        return False
    if np.any(lam < 0) or np.any(nu < 0) or not np.all(np.isfinite(P)):
        return False
    h = Fraction(float(horizon)) / N
    Pq = [sym(qarray(Pj)) for Pj in P]
    M = quadratic_form(model, phi, exact=True) * sign
    PLq = sym(qarray(PL))
    for j in range(N):
        dP = (Pq[j + 1] - Pq[j]) / h
        for Pe in (Pq[j], Pq[j + 1]):
            big = np.empty((n + m, n + m), dtype=object)
            big.fill(Fraction(0))
            big[:n, :n] = dP + A.T @ Pe + Pe @ A
            big[:n, n:] = Pe @ B
            big[n:, :n] = (Pe @ B).T
            for i in range(m):
                big[n + i, n + i] = -Fraction(float(lam[j, i]))
            if verdict(-(big + M)) == "indefinite":
                return False
    return all(verdict(Pq[j] + Fraction(float(nu[j])) * PLq) != "indefinite" for j in range(N + 1))


def _same(computed: Any, cached: Any) -> bool:
    """Whether *cached* is *computed* to the last bit: the same pickle as a round trip of it."""
    return pickle.dumps(pickle.loads(pickle.dumps(computed))) == pickle.dumps(cached)


def exact_checks(problem: Any, cert: Any) -> dict[str, Any]:
    """Seconds of every dissipation check of *cert* on flint and on Fractions, and the verdicts."""
    from workbench.worstcase.certify.adaptive.dissipation import check_rate
    from workbench.worstcase.certify.adaptive.model import build_model
    from workbench.worstcase.certify.certificate import Failed

    d, arr = cert.details, cert.arrays
    centre = d.get("centre")  # a windowed certificate frozen at a centre: its own model
    model = build_model(
        problem.loop, Fraction(d["c"]), centre=None if centre is None else np.asarray(centre, float)
    )
    if isinstance(model, Failed):
        return {"exact_verdicts_agree_and_pass": False, "exact_reason": model.reason}
    flint_s = fractions_s = 0.0
    same = True
    for nm in model.phi_names():
        for sign in (1, -1):
            key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
            args = (arr[f"P_{key}"], arr[f"lam_{key}"], arr[f"nu_{key}"], arr["P_L"])
            t0 = time.perf_counter()
            a = check_rate(model, nm, sign, *args, problem.horizon)
            t1 = time.perf_counter()
            b = check_rate_fractions(model, nm, sign, *args, problem.horizon)
            t2 = time.perf_counter()
            flint_s, fractions_s = flint_s + t1 - t0, fractions_s + t2 - t1
            same = same and a == b and a
    return {
        "exact_flint_s": flint_s,
        "exact_fractions_s": fractions_s,
        "exact_speedup": fractions_s / flint_s if flint_s > 0 else None,
        "exact_verdicts_agree_and_pass": same,
    }


def adaptive_certificates(dbars: tuple[float, ...] | None = None) -> dict[str, Any]:
    """Every adaptive loop at every *dbar* (default the run's), cold and cached (module doc)."""
    from workbench.pipeline.shared import certify_shared
    from workbench.study.model import load_study
    from workbench.worstcase.problem import build_problem

    study = load_study()
    cases: dict[str, Any] = {}
    saved = {k: os.environ.get(k) for k in ("WORKBENCH_CACHE", "WORKBENCH_CACHE_MAX_MB")}
    with tempfile.TemporaryDirectory(prefix="workbench-cert-bench-") as folder:
        os.environ["WORKBENCH_CACHE"] = folder
        os.environ.pop("WORKBENCH_CACHE_MAX_MB", None)
        try:
            for controller in ("mrac", "mrac_smc"):
                problem = build_problem(study, controller=controller, objective="peak", jit=False)
                for dbar in dbars or study.worstcase.region_certified:
                    p = problem.with_dbar(dbar)
                    t0 = time.perf_counter()
                    cold = certify_shared(study.hash, p)
                    t1 = time.perf_counter()
                    cached = certify_shared(study.hash, p)
                    t2 = time.perf_counter()
                    row: dict[str, Any] = {
                        "controller": controller,
                        "dbar": dbar,
                        "certified": cold.certified,
                        "bound": cold.bound,
                        "reason": cold.reason,
                        "cold_s": t1 - t0,
                        "cached_s": t2 - t1,
                        "cached_identical": _same(cold, cached),
                        "recheck_s": cold.details.get("recheck", {}).get("wall_s"),
                        "ratio_to_target": TARGET_S / (t1 - t0),
                    }
                    if cold.certified:
                        row.update(exact_checks(p, cold))
                    cases[f"{controller}_dbar{dbar:g}"] = row
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    slowest = max(c["cold_s"] for c in cases.values())
    return {
        "workbench_s": slowest,
        "peer": f"the {TARGET_S:g} s per-certificate target",
        "peer_s": TARGET_S,
        "ratio": TARGET_S / slowest,
        "cached_max_s": max(c["cached_s"] for c in cases.values()),
        "all_cached_identical": all(c["cached_identical"] for c in cases.values()),
        "cases": cases,
        "note": "wall seconds on a shared machine; cold = computed and stored in an empty cache",
    }
