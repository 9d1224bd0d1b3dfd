"""The validated re-check of a windowed certificate (the argument:
:mod:`workbench.worstcase.certify.adaptive.windowed.argument`): the exact model rebuilt,
every matrix inequality decided in rational arithmetic, the l1 chunks enclosed from above, and
the map evaluated in arb balls at the claim.
"""

from __future__ import annotations

import time
from fractions import Fraction

import numpy as np
from flint import arb, ctx

from workbench.worstcase.certify.adaptive.dissipation import (
    check_lyapunov,
)
from workbench.worstcase.certify.adaptive.excursion import qball
from workbench.worstcase.certify.adaptive.fidelity import centre_matches, model_matches
from workbench.worstcase.certify.adaptive.model import (
    AdaptiveModel,
    build_model,
    qarray,
)
from workbench.worstcase.certify.adaptive.recheck import (
    PRECISION,
    checked_rates,
    passed,
    rounding_terms,
)
from workbench.worstcase.certify.adaptive.windowed.argument import (
    Windowed,
    windowed_map,
)
from workbench.worstcase.certify.adaptive.windowed.constraint import (
    PsiConstraint,
    forms,
    split_holds,
)
from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    NOT_APPLICABLE,
    NOT_VALIDATED,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.problem import WorstCaseProblem
from workbench.worstcase.validated.chunks import l1_chunks
from workbench.worstcase.validated.l1 import float_up

__all__ = ["recheck_windowed"]


def _chunks_validated(
    model: AdaptiveModel, T: float, W: int
) -> dict[str, list[list[arb]]] | Failed:
    """Chunk norms enclosed from above, each channel from one validated partition of
    :math:`[0, T]` (:func:`~workbench.worstcase.validated.chunks.l1_chunks`)."""
    out: dict[str, list[list[arb]]] = {}
    seen: dict[tuple[bytes, int, float], list[arb]] = {}
    for name, (C, D) in model.outputs_f.items():
        rows = []
        for q in range(model.m):
            b = model.Bf[:, q]
            key = (np.asarray(C, float).tobytes(), q, float(D[q]))
            if key in seen:
                rows.append(seen[key])
                continue
            if not np.any(b != 0):
                ch = [abs(arb(float(D[q])))] + [arb(0)] * (W - 1)
            else:
                got = l1_chunks(model.Af, b, C, float(D[q]), horizon=T, windows=W)
                if isinstance(got, str):
                    return Failed(
                        NOT_VALIDATED,
                        f"validated l1 chunks of {name} <- {model.inputs[q]} on [0, {T:.4g}]: "
                        f"{got}",
                    )
                ch = [arb(v) for v in got]
            seen[key] = ch
            rows.append(ch)
        out[name] = rows
    return out


def recheck_windowed(problem: WorstCaseProblem, cert: BoundCertificate) -> Recheck:
    """Independent validated re-check of a windowed certificate (module docstring)."""
    t0 = time.perf_counter()
    d, arr = cert.details, cert.arrays
    if cert.bound is None or "windows" not in d or "claimed" not in arr:
        return Recheck.failed(NOT_APPLICABLE, "the certificate carries no windowed claim")
    if abs(problem.dbar - d.get("dbar", -1)) > 0 or problem.horizon != d.get("horizon_s"):
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another dbar or horizon")
    differs = model_matches(problem.loop)
    if differs is not None:
        return Recheck.failed(differs.status, differs.reason)
    centre = None
    if d.get("centre") is not None:
        centre = np.asarray(d["centre"], float)
        if centre.shape != np.shape(problem.loop.setup["controller"]["theta0"]) or not np.all(
            np.isfinite(centre)
        ):
            return Recheck.failed(CHECK_FAILED, "the certificate's centre has the wrong shape")
        moved = centre_matches(problem.loop, centre)
        if moved is not None:
            return Recheck.failed(moved.status, moved.reason)
    model = build_model(problem.loop, Fraction(d["c"]), centre=centre)
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if list(model.active) != list(d["active"]):
        return Recheck.failed(NOT_APPLICABLE, "the certificate's active regressors differ")
    W = int(d["windows"])
    na = len(model.active)
    claimed_f = np.asarray(arr["claimed"], float)
    if claimed_f.shape != (W, na + 2) or not np.all(np.isfinite(claimed_f)):
        return Recheck.failed(CHECK_FAILED, "the claimed window bounds have the wrong shape")
    PL, alpha = arr["P_L"], Fraction(d["alpha"])
    lyap = check_lyapunov([model.A, qarray(model.Af)], PL, float(alpha))
    if isinstance(lyap, Failed):
        return Recheck.failed(lyap.status, lyap.reason)
    T = float(problem.horizon)
    constraint, exact_forms = None, None
    if "psi_assumed" in arr or "psi_split" in arr:
        if "psi_assumed" not in arr or "psi_split" not in arr:
            return Recheck.failed(CHECK_FAILED, "the psi constraint is incomplete")
        constraint = PsiConstraint(
            np.asarray(arr["psi_assumed"], float), np.asarray(arr["psi_split"], float)
        )
        bad = split_holds(constraint, W, na)
        if bad is not None:
            return Recheck.failed(CHECK_FAILED, bad)
        exact_forms = forms(model, constraint, exact=True)
    rates = checked_rates(model, arr, PL, T, pieces=W, forms=exact_forms)
    if isinstance(rates, Recheck):
        return rates
    old = ctx.prec
    ctx.prec = PRECISION
    try:
        chunks = _chunks_validated(model, T, W)
        if isinstance(chunks, Failed):
            return Recheck.failed(chunks.status, chunks.reason)
        corr, _ = rounding_terms(model, PL, alpha, T, lyap["mu"], lyap["Lam"])
        Pq = qarray(PL)
        Pq = (Pq + Pq.T) * Fraction(1, 2)
        bnorm = [
            qball(max(Fraction(0), model.B[:, q] @ Pq @ model.B[:, q])).sqrt()
            for q in range(model.m)
        ]
        hq = qball(Fraction(T) / W)
        decay = []
        a = qball(alpha)
        for j in range(W):
            decay.append(((-a * j * hq).exp() - (-a * (j + 1) * hq).exp()) / a)
        offset = None
        if centre is not None:  # theta(0) - centre, exact
            theta0 = problem.loop.setup["controller"]["theta0"]
            offset = [qball(Fraction(float(theta0[i])) - Fraction(centre[i])) for i in model.active]
        w = Windowed(
            model, W, qball(Fraction(T)), chunks, bnorm, decay, rates, corr, offset,  # type: ignore[arg-type]
            constraint,
        )  # fmt: skip
        claimed = [[arb(float(v)) for v in row] for row in claimed_f]
        new, info = windowed_map(w, claimed, arb(problem.dbar), ball=True)
        # the map's running maximum makes a decreasing claim count as its envelope: demand the
        # claim itself be non-decreasing, so that it is what was proven
        mono = all(
            claimed_f[k + 1][i] >= claimed_f[k][i] for k in range(W - 1) for i in range(na + 2)
        )
        below = all(
            n < c for nr, cr in zip(new, claimed, strict=True) for n, c in zip(nr, cr, strict=True)
        )
        if not (mono and below):
            return Recheck.failed(
                CHECK_FAILED, "the claimed window bounds are not a strict post-fixed point"
            )
        peak_ball = info["Y"][0]
        for v in info["Y"][1:]:
            peak_ball = peak_ball.max(v)
        return passed(problem, model, float_up(peak_ball), info["delta"], t0)
    finally:
        ctx.prec = old
