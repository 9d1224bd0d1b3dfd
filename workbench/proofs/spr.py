"""Frequency-domain test of W_m(s)(s + p0), the transfer function of (A_c, B_1, C_c)."""

from __future__ import annotations

from workbench.verify.claim import Claim
from workbench.verify.context import TF_TOL, ProofContext, claim, tf_error

ID = "spr"
EQUATION = "24-26"
STATEMENT = "W_m(s)(s + p0) is strictly positive real."


def check(ctx: ProofContext) -> Claim:
    r = ctx.spr
    num, den = ctx.wm_p0
    err = tf_error(ctx.sys_b1, num, den)
    if r.re_positive and r.high_frequency is not None:
        margin = r.high_frequency
    else:
        margin = r.min_re_grid
    agree = (ctx.kyp_strict.verdict == "holds") == r.spr
    verdict = "holds" if r.spr else "fails"
    if err > TF_TOL:
        verdict = "inconclusive"
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=verdict,
        margin=margin,
        method=(
            "exact: Routh test of the denominator, Sturm root count of the even polynomial "
            "E(w^2) = Re[N(jw) D(-jw)] on [0, inf) over the rationals, and the strictly proper "
            "high-frequency limit lim w^2 Re G(jw) (the margin when Re G > 0; else the grid "
            "minimum of Re G). Coefficients are the study's own; the state-space triple is "
            "checked to have this transfer function"
        ),
        evidence={
            **r.to_dict(),
            "num": list(num),
            "den": list(den),
            "state_space_rel_error": err,
            "strict_kyp_verdict": ctx.kyp_strict.verdict,
            "kyp_and_frequency_domain_agree": agree,
            "note": (
                "for G = (s + p0)/(s^2 + b1 s + b0): E(x) = p0 b0 + (b1 - p0) x, so SPR iff "
                "0 < p0 < b1 = 2 zeta_m omega_m; the paper has p0 = b1 = 1: PR, not SPR"
            ),
        },
    )
