"""Certified bounds of the adaptive loops (MRAC, with and without SMC).

:mod:`~workbench.worstcase.certify.adaptive.model` (the loop's error model, exact over the
rationals), :mod:`~workbench.worstcase.certify.adaptive.fidelity` (the proof that the model is
the loop), :mod:`~workbench.worstcase.certify.adaptive.dissipation` (the Lyapunov weight and the
dissipation rate, solved with the settings of
:mod:`~workbench.worstcase.certify.adaptive.attempts`),
:mod:`~workbench.worstcase.certify.adaptive.excursion` (the parameter excursion's fixed point),
:mod:`~workbench.worstcase.certify.adaptive.search` (the search over the certificate's free
parameters, :func:`~workbench.worstcase.certify.adaptive.search.adaptive_bound`; each one's
claim in :mod:`~workbench.worstcase.certify.adaptive.claim`) and
:mod:`~workbench.worstcase.certify.adaptive.recheck` (the independent re-check).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "AdaptiveModel",
    "build_model",
    "check_lyapunov",
    "check_rate",
    "fixed_point",
    "perturbation_bound",
    "adaptive_bound",
    "search_c",
    "recheck_adaptive",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.certify.adaptive.claim import search_c
    from workbench.worstcase.certify.adaptive.dissipation import check_lyapunov, check_rate
    from workbench.worstcase.certify.adaptive.excursion import fixed_point, perturbation_bound
    from workbench.worstcase.certify.adaptive.model import AdaptiveModel, build_model
    from workbench.worstcase.certify.adaptive.recheck import recheck_adaptive
    from workbench.worstcase.certify.adaptive.search import adaptive_bound

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "AdaptiveModel": "workbench.worstcase.certify.adaptive.model",
        "build_model": "workbench.worstcase.certify.adaptive.model",
        "check_lyapunov": "workbench.worstcase.certify.adaptive.dissipation",
        "check_rate": "workbench.worstcase.certify.adaptive.dissipation",
        "fixed_point": "workbench.worstcase.certify.adaptive.excursion",
        "perturbation_bound": "workbench.worstcase.certify.adaptive.excursion",
        "adaptive_bound": "workbench.worstcase.certify.adaptive.search",
        "search_c": "workbench.worstcase.certify.adaptive.claim",
        "recheck_adaptive": "workbench.worstcase.certify.adaptive.recheck",
    },
)
