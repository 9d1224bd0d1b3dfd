"""The certified worst-case bound a design is judged by, from the one certification mechanism.

:func:`certified_bound` hands the worst-case problem to the certification dispatcher
``workbench.worstcase.certify.dispatch.certify_bound`` and, where the dispatcher is not part of this
build, to the adaptive loops' certifier
``workbench.worstcase.certify.adaptive.search.adaptive_bound`` (``mrac``, ``mrac_smc``). Both return
a :class:`~workbench.worstcase.certify.certificate.BoundCertificate` that is ``certified`` only
after a validated re-check; without a certifier, or when it gives no bound, the certificate says so
(``bound = None`` with the reason) and the design reports the bound as missing. No number that is
not proven is ever reported as a bound.
"""

from __future__ import annotations

import importlib
from typing import Any

from workbench.worstcase.certify.certificate import BoundCertificate, BoxCertificate


def _module(name: str) -> Any:
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        return None


def certified_bound(problem: Any) -> BoundCertificate:
    """The certified bound of *problem* (a :class:`~workbench.worstcase.problem.WorstCaseProblem`).

    Returns
    -------
    BoundCertificate
        ``bound = None`` with a reason when there is no certifier or it gives no bound.
    """
    dispatcher = _module("workbench.worstcase.certify.dispatch")
    if dispatcher is not None:
        cert: BoundCertificate = dispatcher.certify_bound(problem)
        return cert
    adaptive = _module("workbench.worstcase.certify.adaptive.search")
    if adaptive is not None and problem.controller in ("mrac", "mrac_smc"):
        cert = adaptive.adaptive_bound(problem)
        return cert
    return BoundCertificate.none(
        "none",
        f"no certified bound for {problem.controller}: this workbench has no certifier for it",
    )


def to_dict(cert: BoundCertificate) -> dict[str, Any]:
    """``{bound, certified, method, reason, assumptions, candidates}``, JSON-able.

    ``bound`` is the certificate's bound only when it is certified.
    """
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


def box_certificate(study: Any, **options: Any) -> BoxCertificate:
    """The certified ``mrac_smc`` bound over the study's uncertainty box, from the same mechanism.

    :func:`workbench.worstcase.certify.box.branch_and_bound.box_bound` with *options*; without the
    adaptive certifier in this build, the result says so (``certified`` false, ``bound`` None).
    """
    boxes = _module("workbench.worstcase.certify.box.branch_and_bound")
    if boxes is None or _module("workbench.worstcase.certify.adaptive.search") is None:
        return BoxCertificate.none(
            "no certified bound over the box: this workbench has no adaptive certifier"
        )
    result: BoxCertificate = boxes.box_bound(study, **options)
    return result
