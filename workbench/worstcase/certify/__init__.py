"""Certified worst-case bounds: the certificate records, the dispatcher and linear loops.

:mod:`~workbench.worstcase.certify.certificate` (the typed outcomes:
:class:`~workbench.worstcase.certify.certificate.BoundCertificate`,
:class:`~workbench.worstcase.certify.certificate.BoxCertificate`,
:class:`~workbench.worstcase.certify.certificate.Recheck` and
:class:`~workbench.worstcase.certify.certificate.Failed`, each with named statuses),
:mod:`~workbench.worstcase.certify.sector` (the sector bound rho(S), in floats and balls),
:mod:`~workbench.worstcase.certify.iteration` (the least fixed point of a monotone map),
:mod:`~workbench.worstcase.certify.dispatch` (which method certifies which loop and objective),
:mod:`~workbench.worstcase.certify.linear` (linear loops), and the sub-packages
:mod:`~workbench.worstcase.certify.fixed_smc` (the fixed controller with SMC),
:mod:`~workbench.worstcase.certify.adaptive` (the adaptive loops) and
:mod:`~workbench.worstcase.certify.box` (an uncertainty box, by branch and bound).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "BoundCertificate",
    "BoxCertificate",
    "Failed",
    "Recheck",
    "PEAK_OBJECTIVES",
    "certify_bound",
    "certify_linear",
    "loop_model",
    "recheck_linear",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.certify.certificate import (
        BoundCertificate,
        BoxCertificate,
        Failed,
        Recheck,
    )
    from workbench.worstcase.certify.dispatch import PEAK_OBJECTIVES, certify_bound
    from workbench.worstcase.certify.linear import certify_linear, loop_model, recheck_linear

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "BoundCertificate": "workbench.worstcase.certify.certificate",
        "BoxCertificate": "workbench.worstcase.certify.certificate",
        "Failed": "workbench.worstcase.certify.certificate",
        "Recheck": "workbench.worstcase.certify.certificate",
        "PEAK_OBJECTIVES": "workbench.worstcase.certify.dispatch",
        "certify_bound": "workbench.worstcase.certify.dispatch",
        "certify_linear": "workbench.worstcase.certify.linear",
        "loop_model": "workbench.worstcase.certify.linear",
        "recheck_linear": "workbench.worstcase.certify.linear",
    },
)
