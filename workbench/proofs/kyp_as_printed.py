"""Eq 26 exactly as printed: P_c A_c + A_c^T P_c = -Q, P_c Bbar_c = C_c, P_c > 0, Q > 0."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim

ID = "kyp-as-printed"
EQUATION = "26"
STATEMENT = (
    "There are P_c = P_c^T > 0 and Q = Q^T > 0 with P_c A_c + A_c^T P_c = -Q and "
    "P_c Bbar_c = C_c (eq 26 as printed)."
)


def check(ctx: ProofContext) -> Claim:
    em = ctx.em
    cb = float((em.C_c.T @ em.Bbar_c)[0, 0])
    bb = float(np.linalg.norm(em.Bbar_c))
    exact = cb == 0.0 and bb > 0
    strict, nonstrict = ctx.kyp_printed, ctx.kyp_printed_nonstrict
    if exact:
        verdict = "fails"
        reason = (
            f"exact: P_c Bbar_c = C_c gives Bbar_c^T P_c Bbar_c = C_c^T Bbar_c = {cb!r} (n* = 2), "
            f"but P_c > 0 and Bbar_c != 0 (norm {bb:.6g}) force Bbar_c^T P_c Bbar_c > 0; no such "
            "P_c exists, with Q > 0 or Q >= 0"
        )
    else:
        verdict = strict.verdict
        reason = strict.reason
    margin = strict.margin if strict.verdict == "fails" else None
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=verdict,
        margin=margin,
        method=(
            "exact algebraic argument (C_c^T Bbar_c computed in floating point, exactly 0 for a "
            "modal plant) and, independently, the margin LMI on (A_c, Bbar_c, C_c) with CLARABEL "
            "and SCS (strict and non-strict), verdicts re-checked; margin = the LMI's certified "
            "bound on t (negative: infeasible)"
        ),
        evidence={
            "reason": reason,
            "C_c^T Bbar_c": cb,
            "lmi_strict": strict.to_dict(),
            "lmi_nonstrict": nonstrict.to_dict(),
            "needed_instead": "P_c B_1 = C_c (see kyp-rel-deg-2): e_bar' is driven by B_1 (eq 24)",
        },
    )
