"""Checks of the stability proof: LMIs (cvxpy), strict positive realness, Lyapunov decrease.

:mod:`~workbench.verify.claims` (``workbench prove``: every claim of :mod:`workbench.proofs`),
:mod:`~workbench.verify.claim` (:class:`~workbench.verify.claim.Claim` and its verdicts),
:mod:`~workbench.verify.context` (what the proofs share), :mod:`~workbench.verify.lmi` (KYP LMIs
solved with cvxpy and re-checked), :mod:`~workbench.verify.exact` (exact re-checks over the
rationals), :mod:`~workbench.verify.spr` (frequency-domain SPR test),
:mod:`~workbench.verify.lyapunov` (Lyapunov functions along trajectories),
:mod:`~workbench.verify.realisation` (minimal and balanced realisations),
:mod:`~workbench.verify.matched` (the matched closed loop's response) and
:mod:`~workbench.verify.regions` (SPR and quadratic-stability regions).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "CLAIMS",
    "prove",
    "VERDICTS",
    "Claim",
    "Verdict",
    "ProofContext",
    "KypResult",
    "SolverRun",
    "kyp_lmi",
    "exact_check",
    "exact_margin",
    "SprResult",
    "spr_test",
    "LyapunovTrace",
    "lyapunov_functions",
    "Triple",
    "balanced",
    "minimal",
    "matched_response",
    "spr_region",
    "quadratic_stability",
    "largest_quadratic_stability",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.verify.claim import VERDICTS, Claim, Verdict
    from workbench.verify.claims import CLAIMS, prove
    from workbench.verify.context import ProofContext
    from workbench.verify.exact import exact_check, exact_margin
    from workbench.verify.lmi import KypResult, SolverRun, kyp_lmi
    from workbench.verify.lyapunov import LyapunovTrace, lyapunov_functions
    from workbench.verify.matched import matched_response
    from workbench.verify.realisation import Triple, balanced, minimal
    from workbench.verify.regions import (
        largest_quadratic_stability,
        quadratic_stability,
        spr_region,
    )
    from workbench.verify.spr import SprResult, spr_test

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "CLAIMS": "workbench.verify.claims",
        "prove": "workbench.verify.claims",
        "VERDICTS": "workbench.verify.claim",
        "Claim": "workbench.verify.claim",
        "Verdict": "workbench.verify.claim",
        "ProofContext": "workbench.verify.context",
        "KypResult": "workbench.verify.lmi",
        "SolverRun": "workbench.verify.lmi",
        "kyp_lmi": "workbench.verify.lmi",
        "exact_check": "workbench.verify.exact",
        "exact_margin": "workbench.verify.exact",
        "SprResult": "workbench.verify.spr",
        "spr_test": "workbench.verify.spr",
        "LyapunovTrace": "workbench.verify.lyapunov",
        "lyapunov_functions": "workbench.verify.lyapunov",
        "Triple": "workbench.verify.realisation",
        "balanced": "workbench.verify.realisation",
        "minimal": "workbench.verify.realisation",
        "matched_response": "workbench.verify.matched",
        "spr_region": "workbench.verify.regions",
        "quadratic_stability": "workbench.verify.regions",
        "largest_quadratic_stability": "workbench.verify.regions",
    },
)
