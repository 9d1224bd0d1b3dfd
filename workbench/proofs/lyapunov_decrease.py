"""Eq 29: V of eq 25 does not increase along disturbance-free closed-loop trajectories."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import SIM_TOL, ProofContext, claim
from workbench.verify.lyapunov import cross_check

ID = "lyapunov-decrease"
EQUATION = "25-29"
STATEMENT = (
    "Along disturbance-free trajectories of the MRAC closed loop, V = e_bar^T P_c e_bar / 2 + "
    "|rho*| theta~^T Gamma^-1 theta~ / 2 satisfies dV/dt = -e_bar^T Q e_bar / 2 <= 0."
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
            method="no P_c: neither the strict nor the non-strict KYP condition holds",
            evidence={
                "kyp_strict": ctx.kyp_strict.verdict,
                "kyp_nonstrict": ctx.kyp_nonstrict.verdict,
            },
        )
    per: list[dict[str, Any]] = []
    worst_rate, worst_step, worst_model = -np.inf, -np.inf, 0.0
    for t in ctx.traces:
        rate = float(np.max(t.Vdot / t.Vdot_scale))
        step = float(np.max(np.diff(t.V)) / t.V[0])
        model = float(np.max(np.abs(t.Vdot - t.Vdot_model) / t.Vdot_scale))
        worst_rate, worst_step = max(worst_rate, rate), max(worst_step, step)
        worst_model = max(worst_model, model)
        per.append(
            {
                "trajectory": t.name,
                "samples": int(t.t.size),
                "V0": float(t.V[0]),
                "V_end": float(t.V[-1]),
                "max_Vdot_over_scale": rate,
                "max_V_increase_over_V0": step,
                "max_rel_Vdot_minus_model": model,
                "e1_end": float(t.e1[-1]),
            }
        )
    ok = worst_rate <= SIM_TOL and worst_step <= SIM_TOL and worst_model <= SIM_TOL
    Q = -(P @ ctx.em.A_c + ctx.em.A_c.T @ P)
    other = cross_check(ctx.study, ctx.plant, ctx.em, ctx.lyapunov_funcs)
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if ok else "fails",
        margin=-worst_rate,
        method=(
            f"P_c from the {which} KYP condition on (A_c, B_1, C_c); closed loop of eqs 11, 15-17, "
            "30-31 (no disturbance) simulated with RK4 at 1 ms for 20 s (r = 0, sine, step), "
            "y_p(0) = 1, theta(0) = mrac.theta0; dV/dt = grad V . f exactly (CasADi) every 10 ms, "
            "relative to the sum of the magnitudes of its terms; also V(t_k+1) - V(t_k) and "
            f"dV/dt against -e_bar^T Q e_bar / 2; tol {SIM_TOL}; margin = -max(dV/dt / scale)"
        ),
        evidence={
            "P_from": which,
            "eig_Q": np.linalg.eigvalsh(0.5 * (Q + Q.T)).tolist(),
            "trajectories": per,
            "cross_check_workbench_control_loop": other,
            "note": (
                "with Q >= 0 singular, V' <= 0 gives bounded e_bar and theta~, but not e_bar in "
                "L2 as the paper concludes after eq 29"
                if which.startswith("non")
                else "Q > 0"
            ),
        },
    )
