"""The non-strict variant: KYP on (A_c, B_1, C_c) with Q >= 0 only."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim
from workbench.verify.exact import exact_check


def analytic_minimal(ctx: ProofContext) -> dict[str, Any] | None:
    """W_m = k/(s^2 + b1 s + b0): companion realisation of k (s + p0)/(s^2 + b1 s + b0) and
    P = k [[b1 p0 + b0, p0], [p0, 1]], for which Q = diag(2 k b0 p0, 2 k (b1 - p0)); checked
    exactly over the rationals."""
    num, den = ctx.wm
    if len(num) != 1 or len(den) != 3:
        return None
    k, b1, b0, p0 = float(num[0]), float(den[1]), float(den[2]), ctx.study.mrac.p0
    A = np.array([[0.0, 1.0], [-b0, -b1]])
    B = np.array([0.0, 1.0])
    C = k * np.array([p0, 1.0])
    P = k * np.array([[b1 * p0 + b0, p0], [p0, 1.0]])
    return {
        "P": P.tolist(),
        "Q_diag": [2 * k * b0 * p0, 2 * k * (b1 - p0)],
        **exact_check(A, B, C, P),
    }


ID = "kyp-rel-deg-2-nonstrict"
EQUATION = "24-26 (corrected, Q >= 0)"
STATEMENT = (
    "There are P_c > 0, Q >= 0 with P_c A_c + A_c^T P_c = -Q and P_c B_1 = C_c "
    "(enough for V' <= 0 in eq 29, not for e_bar in L2)."
)


def check(ctx: ProofContext) -> Claim:
    res = ctx.kyp_nonstrict
    evidence: dict[str, Any] = {
        "full": res.to_dict(),
        "exact_frequency_domain_pr": ctx.spr.pr,
        "exact_certificate_minimal_realisation": analytic_minimal(ctx),
    }
    if res.P is not None:
        P = res.P
        Q = -(P @ ctx.em.A_c + ctx.em.A_c.T @ P)
        evidence["eig_P"] = np.linalg.eigvalsh(P).tolist()
        evidence["eig_Q"] = np.linalg.eigvalsh(0.5 * (Q + Q.T)).tolist()
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=res.verdict,
        margin=res.margin,
        method=(
            "maximise t s.t. tI <= P <= kappa I, PA + A^TP <= 0, PB_1 = C with CLARABEL and SCS on "
            "the full realisation; P re-checked in numpy (tol 1e-7 relative) and over the "
            "rationals; an analytic P for the minimal companion realisation checked exactly; "
            "margin = lambda_min(P)/||P|| in the scaled coordinates"
        ),
        evidence=evidence,
    )
