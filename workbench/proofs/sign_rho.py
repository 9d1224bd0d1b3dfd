"""Eq 36 drops sgn(rho*) from eqs 30-31: valid only if k_p / k_m > 0."""

from __future__ import annotations

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim

ID = "sgn-rho-eq36"
EQUATION = "31, 36"
STATEMENT = "sgn(rho*) = sgn(k_p / k_m) = +1, so eq 36 (without sgn) equals eqs 30-31."


def check(ctx: ProofContext) -> Claim:
    rho = ctx.em.rho_star
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict="holds" if rho > 0 else "fails",
        margin=rho,
        method="k_p = leading numerator coefficient of the design plant's G_p(s); margin = rho*",
        evidence={"k_p": ctx.em.k_p, "k_m": ctx.em.k_m, "rho_star": rho},
    )
