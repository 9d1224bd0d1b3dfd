"""The non-strict variant: KYP on (A_c, B_1, C_c) with Q >= 0 only."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.verify.context import ProofContext, claim

ID = "kyp-rel-deg-2-nonstrict"
EQUATION = "24-26 (corrected, Q >= 0)"
STATEMENT = (
    "There are P_c > 0, Q >= 0 with P_c A_c + A_c^T P_c = -Q and P_c B_1 = C_c "
    "(enough for V' <= 0 in eq 29, not for e_bar in L2)."
)


def check(ctx: ProofContext) -> dict[str, Any]:
    res = ctx.kyp_nonstrict
    evidence: dict[str, Any] = {"full": res.as_dict(), "exact_frequency_domain_pr": ctx.spr.pr}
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
            "the full realisation; P re-checked in numpy (tol 1e-7 relative); margin = "
            "lambda_min(P)/||P|| in the scaled coordinates"
        ),
        evidence=evidence,
    )
