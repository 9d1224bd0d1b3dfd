"""Eqs 22-24: the filtered error model and the transformation to e_bar."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import SIM_TOL, TF_TOL, ProofContext, claim, decades, tf_error

ID = "error-model"
EQUATION = "18-24"
STATEMENT = (
    "C_c^T Bbar_c = 0 (n* = 2); C_c^T (sI - A_c)^-1 B_1 = W_m(s)(s + p0) with "
    "B_1 = A_c Bbar_c + p0 Bbar_c; rho* theta4* = 1; and along closed-loop trajectories "
    "e_bar' = A_c e_bar + B_1 rho* theta~^T phi, e_1 = C_c^T e_bar."
)


def check(ctx: ProofContext) -> Claim:
    em = ctx.em
    cb = float((em.C_c.T @ em.Bbar_c)[0, 0])
    cb_rel = abs(cb) / (np.linalg.norm(em.C_c) * np.linalg.norm(em.Bbar_c))
    err_b1 = tf_error(ctx.sys_b1, *ctx.wm_p0)
    num, den = ctx.wm
    from workbench.verify.realisation import triple

    err_bc = tf_error(triple(em.A_c, em.B_c, em.C_c), np.asarray(num) * em.rho_star, den)
    rho_t4 = abs(em.rho_star * em.theta_star[-1] - 1.0)
    res = max(float(np.max(t.ebar_residual)) for t in ctx.traces)
    e1_res = max(
        float(np.max(np.abs(t.e1_residual)) / max(np.max(np.abs(t.e1)), 1e-300)) for t in ctx.traces
    )
    tf_worst = max(err_b1, err_bc, cb_rel, rho_t4)
    sim_worst = max(res, e1_res)
    ok = tf_worst <= TF_TOL and sim_worst <= SIM_TOL
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if ok else "fails",
        margin=min(decades(tf_worst, TF_TOL), decades(sim_worst, SIM_TOL)),
        method=(
            "transfer functions of the state-space triples at complex test points against the "
            "polynomials built from the study; the time derivative of e_bar (CasADi, exact) along "
            "an independent closed loop in original coordinates (eqs 11, 15-17, 30-31, RK4 1 ms, "
            "20 s, three references) against eq 24; margin = log10(tol / error), tol "
            f"{TF_TOL} (transfer functions), {SIM_TOL} (trajectories)"
        ),
        evidence={
            "C_c^T Bbar_c": cb,
            "rel_error_B_1_vs_Wm_s_plus_p0": err_b1,
            "rel_error_B_c_vs_rho_Wm": err_bc,
            "rho_star_theta4_minus_1": rho_t4,
            "max_rel_residual_eq24": res,
            "max_rel_residual_e1": e1_res,
            "trajectories": [t.name for t in ctx.traces],
            "notes": (
                "eq 22's Bbar_c (s + p0) rho* equals B_c (s + p0) because theta4* rho* = 1; "
                "the text before eq 24 refers to an 'equation (38)' that does not exist (eq 22)."
            ),
        },
    )
