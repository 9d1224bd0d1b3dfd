"""theta* makes the closed loop of eqs 14-21 equal to the reference model W_m(s)."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import S_POINTS, TF_TOL, ProofContext, claim, decades, tf_error
from workbench.verify.matched import matched_response

SIM_MATCH_TOL = 1e-7  # relative: RK4 at 1 ms against lsim (first-order hold)

ID = "matching"
EQUATION = "14-21"
STATEMENT = (
    "With theta = theta* (theta4* = k_m/k_p and the matching identity), the closed loop from r "
    "to y_p is W_m(s); in state space C_c^T (sI - A_c)^-1 B_c theta4* = W_m(s) with the "
    "derived B_c = [B_p; g; 0]."
)


def _loop_tf_error(ctx: ProofContext) -> float:
    """Eq 14 as transfer functions, pointwise: y/r = G u/r, u (1 - t1/L - G (t2/L + t3)) = t4 r."""
    th, m = ctx.em.theta_star, ctx.study.mrac
    num, den = ctx.wm
    worst = 0.0
    for s in S_POINTS:
        G = ctx.plant.transfer_function(s)
        lam = np.polyval(m.lambda_den, s)
        alpha = np.array([s**k for k in range(len(m.lambda_den) - 2, -1, -1)])
        n1 = len(alpha)
        t1, t2, t3, t4 = th[:n1], th[n1 : 2 * n1], th[2 * n1], th[2 * n1 + 1]
        u_r = t4 / (1 - t1 @ alpha / lam - G * (t2 @ alpha / lam + t3))
        ref = np.polyval(num, s) / np.polyval(den, s)
        worst = max(worst, abs(G * u_r - ref) / abs(ref))
    return worst


def check(ctx: ProofContext) -> Claim:
    num, den = ctx.wm
    err_loop = _loop_tf_error(ctx)
    err_ss = tf_error(ctx.sys_bbar, num, den)
    poly = np.real(np.poly(ctx.em.A_c))
    lam0 = np.polydiv(ctx.study.mrac.lambda_den, np.asarray(num) / num[0])[0]
    expected = np.polymul(np.polymul(ctx.study.mrac.lambda_den, lam0), den)
    expected = np.polymul(expected, np.asarray(ctx.plant.transfer_function.num) / ctx.em.k_p)
    err_poly = float(np.max(np.abs(poly - expected)) / np.max(np.abs(expected)))
    sim = matched_response(ctx.plant, ctx.study.mrac, ctx.em.theta_star)
    worst = max(err_loop, err_ss)
    ok = worst <= TF_TOL and sim["rel_error"] <= SIM_MATCH_TOL
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if ok else "fails",
        margin=min(decades(worst, TF_TOL), decades(sim["rel_error"], SIM_MATCH_TOL)),
        method=(
            "transfer functions evaluated at complex test points: eq 14 closed loop from the "
            "plant's G_p(s) and the filters alpha/Lambda, and the state-space (A_c, Bbar_c, C_c) "
            "by linear solves, against W_m(s); and a simulation of plant + filters with "
            "u = theta*^T w (RK4, CasADi) against W_m r (scipy lsim); margin = log10(tol / max "
            f"rel. error), tol {TF_TOL} (transfer functions), {SIM_MATCH_TOL} (simulation)"
        ),
        evidence={
            "theta_star": ctx.em.theta_star.tolist(),
            "k_p": ctx.em.k_p,
            "k_m": ctx.em.k_m,
            "plant_tf": {
                "num": list(ctx.plant.transfer_function.num),
                "den": list(ctx.plant.transfer_function.den),
            },
            "max_rel_error_eq14_loop": err_loop,
            "max_rel_error_state_space": err_ss,
            "det_sI_minus_A_c": poly.tolist(),
            "Lambda_Zp_Lambda0_Rm": expected.tolist(),
            "char_poly_rel_error": err_poly,
            "test_points": [[p.real, p.imag] for p in S_POINTS],
            "simulation": sim,
        },
    )
