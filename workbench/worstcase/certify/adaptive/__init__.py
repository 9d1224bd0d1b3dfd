"""Certified bounds of the adaptive loops (MRAC, with and without SMC).

:mod:`~workbench.worstcase.certify.adaptive.model` (the loop's error model, exact over the
rationals), :mod:`~workbench.worstcase.certify.adaptive.dissipation` (the Lyapunov weight and the
dissipation rate), :mod:`~workbench.worstcase.certify.adaptive.excursion` (the parameter excursion's
fixed point), :mod:`~workbench.worstcase.certify.adaptive.search` (the search over the certificate's
free parameters, :func:`~workbench.worstcase.certify.adaptive.search.adaptive_bound`) and
:mod:`~workbench.worstcase.certify.adaptive.recheck` (the independent re-check).
"""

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
        "search_c": "workbench.worstcase.certify.adaptive.search",
        "recheck_adaptive": "workbench.worstcase.certify.adaptive.recheck",
    },
)
