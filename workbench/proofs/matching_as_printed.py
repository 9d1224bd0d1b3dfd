"""Eq 21 as printed, B_c = [B_p; 0; 0]: does it reproduce W_m(s)?"""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import SIM_TOL, TF_TOL, ProofContext, claim, decades, tf_error
from workbench.verify.realisation import triple

ID = "matching-as-printed"
EQUATION = "20-21"
STATEMENT = (
    "With eq 21's printed B_c = [B_p; 0; 0], C_c^T (sI - A_c)^-1 B_c theta4* = W_m(s), and the "
    "error equation (18) e' = A_c e + B_c (u_p - theta*^T w) holds along closed-loop trajectories."
)


def check(ctx: ProofContext) -> Claim:
    em = ctx.em
    num, den = ctx.wm
    printed = triple(em.A_c, em.Bbar_c_printed, em.C_c)
    err = tf_error(printed, num, den)
    res = max(float(np.max(t.ebar_residual_printed)) for t in ctx.traces)
    res_derived = max(float(np.max(t.ebar_residual)) for t in ctx.traces)
    from workbench.plant.model import statespace_to_tf

    tf = statespace_to_tf(em.A_c, em.Bbar_c_printed, em.C_c.T, np.zeros(1))
    worst = max(err / TF_TOL, res / SIM_TOL)
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if worst <= 1 else "fails",
        margin=decades(err, TF_TOL),
        method=(
            "transfer function of (A_c, B_c,printed theta4*, C_c) at complex test points against "
            "W_m(s); residual of eq 24 with the printed B_c along simulated trajectories; margin "
            f"= log10(tol / max rel. error), tol {TF_TOL}"
        ),
        evidence={
            "max_rel_error_vs_W_m": err,
            "printed_tf": {"num": list(tf.num), "den": list(tf.den)},
            "max_rel_residual_eq24_printed_B_c": res,
            "max_rel_residual_eq24_derived_B_c": res_derived,
            "derivation": (
                "eq 15 drives w1 with u_p, so u_p - theta*^T w enters w1' through g: "
                "B_c = [B_p; g; 0]. The printed A_c agrees with the derivation (row 2 holds "
                "g theta3* C_p^T, F + g theta1*^T, g theta2*^T); eq 20 as printed "
                "(Y_c' = A_c Y_c + B_c u_p) double-counts theta*: it should read "
                "Y_c' = A_c Y_c + B_c theta4* r + B_c (u_p - theta*^T w)."
            ),
        },
    )
