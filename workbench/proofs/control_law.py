"""Eq 30: u_p = (s + p0) theta^T phi = theta^T w + theta'^T phi, no differentiator needed."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import SIM_TOL, ProofContext, claim, decades

ID = "control-law"
EQUATION = "30"
STATEMENT = (
    "u_p = theta^T w - phi^T Gamma phi e_1 sgn(rho*) equals (s + p0)(theta^T phi), i.e. "
    "d/dt(theta^T phi) + p0 theta^T phi = u_p along closed-loop trajectories."
)


def check(ctx: ProofContext) -> Claim:
    worst = max(float(np.max(np.abs(t.up_residual))) for t in ctx.traces)
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if worst <= SIM_TOL else "fails",
        margin=decades(worst, SIM_TOL),
        method=(
            "d/dt(theta^T phi) by exact CasADi differentiation along simulated trajectories of "
            "the closed loop, compared with eq 30's u_p; relative residual, margin = "
            f"log10(tol / residual), tol {SIM_TOL}"
        ),
        evidence={"max_rel_residual": worst, "trajectories": [t.name for t in ctx.traces]},
    )
