"""Beyond the paper: one P for a box of plants (the study's ``[uncertainty]`` box)."""

from __future__ import annotations

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim
from workbench.verify.regions import common_p_obstruction, largest_quadratic_stability

ID = "common-p-robustness"
EQUATION = "25-26 (robustness)"
STATEMENT = (
    "One P_c satisfies the rel-deg-2 KYP conditions for every plant whose first-mode frequency "
    "and damping lie in the study's uncertainty box (uncertainty.omega_scale, zeta_scale)."
)


def check(ctx: ProofContext) -> Claim:
    if ctx.plant.n_states != 2:
        return claim(
            ID,
            EQUATION,
            STATEMENT,
            verdict="inconclusive",
            margin=None,
            method="the box of first-mode frequency and damping is defined for one-mode plants",
            evidence={"plant_states": ctx.plant.n_states},
        )
    box = ctx.study.uncertainty
    delta = max(abs(v - 1) for v in (*box.omega_scale, *box.zeta_scale))
    obstruction = common_p_obstruction(
        ctx.plant,
        ctx.study.mrac,
        delta,
        omega_scale=box.omega_scale,
        zeta_scale=box.zeta_scale,
    )
    quad = largest_quadratic_stability(ctx.plant, ctx.study.mrac, upper=0.5, iterations=6)
    verdict = "fails" if obstruction["impossible"] else "inconclusive"
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=verdict,
        margin=0.0 if obstruction["impossible"] else None,
        method=(
            "exact: B_1 depends on the plant through theta1* = 2 zeta omega - b1 (the w1 row), so "
            "P B_1 = C_c for two plants gives P (B_1 - B_1') = 0, impossible for P > 0 when "
            "B_1 != B_1'; the largest uncertainty is therefore 0. Also: quadratic stability of "
            "the loop with the nominal theta* frozen (affine in (w^2, 2 zeta w): corner LMIs "
            "cover the box), largest relative box by bisection, P re-checked in numpy"
        ),
        evidence={
            "box": box.model_dump(mode="json"),
            "obstruction": obstruction,
            "largest_uncertainty_common_kyp_P": 0.0 if obstruction["impossible"] else None,
            "frozen_theta_quadratic_stability": quad,
            "note": (
                "the adaptive proof needs a P per (fixed, unknown) plant, not a common one; each "
                "plant's own (A_c, B_1, C_c) has the transfer function W_m(s)(s + p0), so the "
                "per-plant verdict equals the nominal one"
            ),
        },
    )
