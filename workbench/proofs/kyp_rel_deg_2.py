"""The condition the n* = 2 proof needs: KYP on (A_c, B_1, C_c) with Q > 0."""

from __future__ import annotations

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim

ID = "kyp-rel-deg-2"
EQUATION = "24-26 (corrected)"
STATEMENT = (
    "There are P_c > 0, Q > 0 with P_c A_c + A_c^T P_c = -Q and P_c B_1 = C_c "
    "(the KYP lemma for W_m(s)(s + p0), needed for e_bar in L2 in eq 29)."
)


def check(ctx: ProofContext) -> Claim:
    full, mini = ctx.kyp_strict, ctx.kyp_strict_minimal
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=full.verdict,
        margin=full.margin,
        method=(
            "maximise t s.t. tI <= P <= kappa I, PA + A^TP <= -tI, PB_1 = C (balanced, unit-scaled "
            "data) with CLARABEL and SCS on the full non-minimal realisation (the one V uses) and "
            "on a minimal one; holds only with a P re-checked in numpy; fails only with a dual "
            "certificate or the exact frequency-domain test (the strict LMI implies SPR for any "
            "realisation: Re G(jw) = B^T X* Q X B > 0 and w^2 Re G(jw) -> B^T Q B > 0). "
            "The full realisation has hidden modes at the roots of Lambda Z_p Lambda_0 (dims in "
            "the evidence); its verdict is the one V needs, the minimal one is the KYP lemma's "
            "setting. margin: re-checked eigenvalue margin (holds) or the smallest optimal t"
        ),
        evidence={
            "full": full.to_dict(),
            "minimal": mini.to_dict(),
            "exact_frequency_domain": ctx.spr.to_dict(),
            "solver_disagreement_t": full.disagreement,
        },
    )
