"""The certified worst-case bound a design is judged by, from the one certification dispatcher.

:func:`certified_bound` hands the worst-case problem to
``workbench.worstcase.certify.certify_bound`` (every controller's certified bound, returned
as a :class:`~workbench.worstcase.certificate.BoundCertificate`). Where that dispatcher is not
part of the installed workbench, or gives no bound for the loop, the certificate says so
(``bound = None`` with the reason): the design then reports the bound as missing and never
substitutes a number that is not proven.
"""

from __future__ import annotations

import importlib
from typing import Any

from workbench.worstcase.certificate import BoundCertificate


def certified_bound(problem: Any) -> BoundCertificate:
    """The certified bound of *problem* (a :class:`~workbench.worstcase.problem.WorstCaseProblem`).

    Returns
    -------
    BoundCertificate
        From the dispatcher; ``bound = None`` with a reason when there is no certifier or it
        gives no bound.
    """
    try:
        module = importlib.import_module("workbench.worstcase.certify")
    except ModuleNotFoundError:
        return BoundCertificate.none(
            "none",
            f"no certified bound for {problem.controller}: this workbench has no "
            "certification dispatcher (workbench.worstcase.certify)",
        )
    cert: BoundCertificate = module.certify_bound(problem)
    return cert


def certificate_dict(cert: BoundCertificate) -> dict[str, Any]:
    """``{bound, certified, method, reason, candidates}`` of a certificate, JSON-able."""
    return {
        "bound": cert.bound if cert.certified else None,
        "certified": cert.certified,
        "method": cert.method,
        "reason": cert.reason
        if cert.certified or cert.reason
        else "a bound was computed but not re-checked",
        "assumptions": list(cert.assumptions),
        "candidates": dict(cert.candidates),
    }
