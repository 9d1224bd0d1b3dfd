"""Eq 27 as printed against the derivative of V along the error model."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import SIM_TOL, ProofContext, claim, decades

ID = "lyapunov-derivative-as-printed"
EQUATION = "27"
STATEMENT = (
    "dV/dt = -e_bar^T Q e_bar / 2 - e_bar^T P_c Bbar_c rho* theta~^T phi + "
    "theta~^T Gamma^-1 theta~' |rho*| (eq 27 as printed)."
)


def check(ctx: ProofContext) -> Claim:
    P, which = ctx.lyapunov_P
    if P is None:
        return claim(
            ID,
            EQUATION,
            STATEMENT,
            verdict="inconclusive",
            margin=None,
            method="no P_c available",
            evidence={},
        )
    printed = max(
        float(np.max(np.abs(t.Vdot_eq27_printed - t.Vdot) / t.Vdot_scale)) for t in ctx.traces
    )
    derived = max(
        float(np.max(np.abs(t.Vdot_eq27_derived - t.Vdot) / t.Vdot_scale)) for t in ctx.traces
    )
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if printed <= SIM_TOL else "fails",
        margin=decades(printed, SIM_TOL),
        method=(
            "the printed right-hand side and the derived one, -e_bar^T Q e_bar / 2 + "
            "e_bar^T P_c B_1 rho* theta~^T phi + theta~^T Gamma^-1 theta~' |rho*|, evaluated along "
            f"the simulated trajectories (P_c from the {which} KYP condition) against the exact "
            f"dV/dt; relative to the size of dV/dt's terms, tol {SIM_TOL}"
        ),
        evidence={
            "max_rel_error_printed": printed,
            "max_rel_error_derived": derived,
            "derivation": (
                "e_bar' = A_c e_bar + B_1 rho* theta~^T phi (eq 24) gives the cross term "
                "+e_bar^T P_c B_1 rho* theta~^T phi; it cancels the adaptive-law term only if "
                "P_c B_1 = C_c. The printed sign and Bbar_c (with eq 26's P_c Bbar_c = C_c) do "
                "not cancel it."
            ),
        },
    )
