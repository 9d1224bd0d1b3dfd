"""A_c is Hurwitz: its eigenvalues are the roots of Lambda Z_p Lambda_0 R_m."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim

ID = "a-c-hurwitz"
EQUATION = "21, 26"
STATEMENT = "A_c is Hurwitz (needed for P_c A_c + A_c^T P_c = -Q with Q > 0 and P_c > 0)."


def check(ctx: ProofContext) -> Claim:
    eig = np.linalg.eigvals(ctx.em.A_c)
    worst = float(np.max(eig.real))
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if worst < 0 else "fails",
        margin=-worst,
        method="numpy eigenvalues of A_c; margin = -max Re(lambda)",
        evidence={"eigenvalues": [[float(e.real), float(e.imag)] for e in eig]},
    )
