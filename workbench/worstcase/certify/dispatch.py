"""One entry point for every certified worst-case bound: :func:`certify_bound`.

========================  ==========================================================
controller                argument
========================  ==========================================================
``open_loop``, ``fixed``, validated l1 norm (:mod:`~workbench.worstcase.certify.linear`)
``ideal``
``fixed_smc``             loop transformation + small gain
                          (:mod:`~workbench.worstcase.certify.fixed_smc.small_gain`) and the
                          star-norm LMI (:mod:`~workbench.worstcase.certify.fixed_smc.star_norm`):
                          the tighter certified one is the bound, both are ``candidates``
``mrac``, ``mrac_smc``    the excursion fixed point
                          (:func:`workbench.worstcase.certify.adaptive.search.adaptive_bound`)
                          and the windowed certificate
                          (:func:`workbench.worstcase.certify.adaptive.windowed.search.windowed_bound`):
                          both are tried, the tighter certified one is the bound
========================  ==========================================================

Every method tried is listed in ``details["methods_tried"]``: its name, its bound (``None``
where it gave none), whether it was certified, its reason and its seconds.

The linear and ``fixed_smc`` arguments bound ``sup_{t<=T} |y(t)|``, so they serve the ``peak``
and ``final`` objectives alike (and, with ``for_all_t``, ``sup_{t>=0} |y(t)|``); other
objectives get no bound (``None`` with the reason). A bound is ``certified`` only after its
independent re-check in validated or exact arithmetic.
"""

from __future__ import annotations

import time
from dataclasses import replace
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.control.loop import ADAPTIVE_CONTROLLERS
from workbench.worstcase.certify.adaptive.attempts import remembered
from workbench.worstcase.certify.adaptive.search import adaptive_bound
from workbench.worstcase.certify.adaptive.windowed.search import windowed_bound
from workbench.worstcase.certify.certificate import BoundCertificate

PEAK_OBJECTIVES = ("peak", "final")


def _tried(certs: list[BoundCertificate], seconds: list[float]) -> list[dict[str, Any]]:
    """One entry per method tried: method, bound (None unless certified), reason, seconds."""
    return [
        {
            "method": c.method,
            "bound": c.bound if c.certified else None,
            "certified": c.certified,
            "reason": c.reason,
            "seconds": s,
        }
        for c, s in zip(certs, seconds, strict=True)
    ]


def _adaptive(problem: Any) -> BoundCertificate:
    """Both adaptive methods, the tighter kept. Where the single fixed point closes, the
    windowed search also tries its tightest ``c``, first
    (:data:`~workbench.worstcase.certify.adaptive.windowed.search.FIRST_C`) and skips what
    cannot end below its bound (``beat``); where it does not close (the adaptation moves theta
    far), the windowed search also descends to smaller ``c``
    (:data:`~workbench.worstcase.certify.adaptive.windowed.search.DESCEND`) and re-centres
    on the finer window count
    (:data:`~workbench.worstcase.certify.adaptive.windowed.search.REFINE`)."""
    t0 = time.perf_counter()
    with remembered():  # both methods' storage LMIs begin where the other's were proven
        single = adaptive_bound(problem)
        t1 = time.perf_counter()
        if single.certified and single.bound is not None:  # what the windowed search must beat
            c = single.details.get("c")
            first_c = None if c is None else float(Fraction(str(c)))
            windowed = windowed_bound(problem, beat=float(single.bound), first_c=first_c)
        else:
            windowed = windowed_bound(problem, descend=True)
    return _tightest([single, windowed], [t1 - t0, time.perf_counter() - t1])


def _tightest(
    certs: list[BoundCertificate], seconds: list[float] | None = None
) -> BoundCertificate:
    """The certified certificate with the smallest bound; every method's value as candidates.

    With *seconds* (one per certificate) ``details["methods_tried"]`` lists every method.
    """
    candidates: dict[str, float | None] = {}
    for c in certs:
        candidates.update({c.method: c.bound if c.certified else None})
    tried = {} if seconds is None else {"methods_tried": _tried(certs, seconds)}
    sound = [c for c in certs if c.certified and c.bound is not None]
    if not sound:
        reasons = "; ".join(f"{c.method}: {c.reason}" for c in certs)
        none = BoundCertificate.none(certs[0].method, reasons, candidates=candidates)
        return replace(none, details={**none.details, **tried})
    best = min(sound, key=lambda c: float(c.bound))  # type: ignore[arg-type]
    others = {
        f"{c.method}.{key}": value
        for c in certs
        if c is not best
        for key, value in c.arrays.items()
        if not (key in best.arrays and np.array_equal(best.arrays[key], value))
    }
    notes = {c.method: c.reason for c in certs if c.reason}
    details = {**best.details, **({"other_methods": notes} if notes else {}), **tried}
    return replace(best, candidates=candidates, arrays={**best.arrays, **others}, details=details)


#: Why the adaptive loops get no bound for all t (``for_all_t``): the honest answer.
FINITE_HORIZON_ONLY = (
    "finite horizon only: the excursion argument bounds theta's drift on [0, T] through "
    "adaptation integrals whose dissipation bounds grow with T, and no invariant set of the "
    "adaptive loop is proven, so no bound for all t is claimed"
)


def certify_bound(problem: Any, *, for_all_t: bool = False) -> BoundCertificate:
    """The certified upper bound of *problem*'s objective over every ``|d| <= dbar``.

    Parameters
    ----------
    problem : WorstCaseProblem
        Its ``loop``, ``controller``, ``objective``, ``dbar`` and ``horizon`` are used.
    for_all_t : bool
        Bound ``sup_{t >= 0}`` instead of ``sup_{t <= T}``: the linear loops by their l1 norm
        over ``[0, inf)``, ``fixed_smc`` by the small gain on those norms and by the star-norm
        ellipsoid (invariant, so it holds on any horizon); the adaptive loops get none
        (:data:`FINITE_HORIZON_ONLY`).

    Returns
    -------
    BoundCertificate
        ``details.wall_s`` holds the time spent.
    """
    t0 = time.perf_counter()
    cert = _dispatch(problem, for_all_t=for_all_t)
    return replace(cert, details={**cert.details, "wall_s": time.perf_counter() - t0})


def _dispatch(problem: Any, *, for_all_t: bool) -> BoundCertificate:
    controller = problem.controller
    if controller in ADAPTIVE_CONTROLLERS:
        if for_all_t:
            return BoundCertificate.none("none", FINITE_HORIZON_ONLY)
        return _adaptive(problem)
    if problem.objective not in PEAK_OBJECTIVES:
        return BoundCertificate.none(
            "none",
            f"certified bounds cover the objectives {', '.join(PEAK_OBJECTIVES)}, "
            f"not {problem.objective}",
        )
    if getattr(problem.loop, "compensator", None) is not None:
        from workbench.worstcase.certify.fixed_smc.small_gain import certify_small_gain
        from workbench.worstcase.certify.fixed_smc.star_norm import certify_lmi

        return _tightest([certify_small_gain(problem, for_all_t=for_all_t), certify_lmi(problem)])
    from workbench.worstcase.certify.linear import certify_linear

    return certify_linear(problem, for_all_t=for_all_t)
