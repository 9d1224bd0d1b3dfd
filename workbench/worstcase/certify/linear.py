r"""Certified peak bound of a linear loop: the validated l1 norm of its impulse response.

For :math:`\dot x = A x + B d,\ y = C x + D d` from rest, every measurable :math:`|d| \le \bar d`
gives :math:`|y(t)| \le \bar d (\|h\|_{1,[0,t]} + |D|) \le \bar d (\|h\|_{1,[0,T]} + |D|)` for
:math:`t \le T` (:mod:`workbench.worstcase.linear.bounds`), so one number bounds both ``peak`` and
``final``. The state-space data are proven affine on the loop's expression graph
(:func:`~workbench.worstcase.linear.affine.affine_model`) and the norm is enclosed in ball
arithmetic (:func:`~workbench.worstcase.validated.l1.l1_upper`).

The same argument with the l1 norm over :math:`[0, \infty)` (``for_all_t``, a Hurwitz loop:
:func:`~workbench.worstcase.validated.tail.l1_infinite`, the finite part plus a tail proven by an
exact Lyapunov decay) bounds :math:`|y(t)|` for every :math:`t \ge 0`.

:func:`recheck_linear` re-derives everything from the loop and the certificate's stored claims:
the stored matrices must be the loop's, the stored l1 claim must be at least the validated
upper bound, and the bound at least :math:`\bar d` times the claim (in ball arithmetic).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from flint import arb

from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    NOT_APPLICABLE,
    NOT_VALIDATED,
    PASSED,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.linear.affine import AffineModel, affine_model
from workbench.worstcase.validated.l1 import L1Bound, float_up
from workbench.worstcase.validated.tail import validated_l1

METHOD = "validated-l1"
ASSUMPTIONS = (
    "d measurable with |d(t)| <= dbar on [0, T]; rate and energy limits, if any, are not used "
    "(the bound holds for the larger set)",
    "loop started at rest (x0 an equilibrium) with the control on and r = 0",
    "state-space data: the Jacobian of the loop's CasADi expression evaluated in double "
    "precision, each float taken as the exact number it represents",
)


def loop_model(
    loop: Any, *, inputs: tuple[str, ...] = ("d",), outputs: tuple[str, ...] = ("y",)
) -> AffineModel | Failed:
    """:func:`affine_model` of ``loop.rhs`` (or of ``loop.compensator`` when *inputs* has v)."""
    function = loop.compensator if "v" in inputs else loop.rhs
    if function is None:
        return Failed(NOT_APPLICABLE, "the loop has no compensator channel")
    labels = tuple(getattr(loop, "state_labels", ())) or None
    return affine_model(function, loop.x0, inputs=inputs, outputs=outputs, labels=labels)


def model_arrays(model: AffineModel) -> dict[str, np.ndarray]:
    """The certificate's copy of the model."""
    return {"A": model.A, "B": model.B, "C": model.C, "D": model.D}


def same_model(cert: BoundCertificate, model: AffineModel) -> bool:
    """Whether the certificate's stored matrices are exactly the model's."""
    return all(
        key in cert.arrays and np.array_equal(np.asarray(cert.arrays[key]), value)
        for key, value in model_arrays(model).items()
    )


def certify_linear(problem: Any, *, for_all_t: bool = False) -> BoundCertificate:
    """Validated l1 bound of a linear loop (objectives ``peak`` and ``final``).

    With *for_all_t* the l1 norm is taken over ``[0, inf)``
    (:func:`~workbench.worstcase.validated.tail.l1_infinite`), so the bound holds for every
    ``t >= 0``, not only up to the problem's horizon (``details.for_all_t``).
    """
    model = loop_model(problem.loop)
    if isinstance(model, Failed):
        return BoundCertificate.none(METHOD, model.reason)
    A, b, c, d = model.channel("y", "d")
    norm = validated_l1(A, b, c, d, horizon=problem.horizon, for_all_t=for_all_t)
    if not norm.certified or norm.upper is None:
        return BoundCertificate.none(METHOD, f"l1 norm not validated: {norm.reason}")
    bound = float_up(arb(problem.dbar) * arb(norm.upper))
    if not math.isfinite(bound):
        return BoundCertificate.none(METHOD, "the l1 bound is not finite")
    cert = BoundCertificate(
        bound=bound,
        certified=False,
        method=METHOD,
        assumptions=ASSUMPTIONS,
        candidates={METHOD: bound},
        arrays=model_arrays(model),
        details={
            "l1": {"yd": norm.upper},
            "l1_lower": {"yd": norm.lower},
            "dbar": problem.dbar,
            "horizon_s": None if for_all_t else problem.horizon,
            **(
                {
                    "for_all_t": True,
                    "l1_tail": {"yd": norm.details.get("tail")},
                    "finite_horizon_s": norm.details.get("finite_horizon_s"),
                }
                if for_all_t
                else {}
            ),
            "states": list(model.states),
            "pieces": norm.intervals,
        },
    )
    return _with_verdict(cert, recheck_linear(cert, problem, norms={"yd": norm}))


def _with_verdict(cert: BoundCertificate, check: Recheck) -> BoundCertificate:
    from dataclasses import replace

    if check.ok:
        return replace(cert, certified=True)
    return BoundCertificate.none(
        cert.method, f"re-check failed: {check.reason}", candidates=cert.candidates
    )


def claims_hold(
    claims: dict[str, float],
    norms: dict[str, L1Bound] | None,
    model: AffineModel,
    horizon: float,
    *,
    for_all_t: bool = False,
) -> tuple[Recheck, dict[str, L1Bound]]:
    """Every claimed l1 norm at least its validated upper bound (computed unless given; over
    ``[0, horizon]``, or over ``[0, inf)`` with *for_all_t*)."""
    names = {"yd": ("y", "d"), "yv": ("y", "v"), "sd": ("s", "d"), "sv": ("s", "v")}
    done: dict[str, L1Bound] = dict(norms or {})
    for key, claim in claims.items():
        if key not in done:
            done[key] = validated_l1(
                *model.channel(*names[key]), horizon=horizon, for_all_t=for_all_t
            )
        upper = done[key].upper
        if upper is None:
            return Recheck.failed(
                NOT_VALIDATED, f"l1 norm {key} not validated: {done[key].reason}"
            ), done
        if not arb(float(claim)) >= arb(upper):
            return Recheck.failed(
                CHECK_FAILED, f"claimed l1 norm {key} = {claim!r} is below its validated bound"
            ), done
    return Recheck(ok=True, status=PASSED), done


def recheck_linear(
    cert: BoundCertificate, problem: Any, *, norms: dict[str, L1Bound] | None = None
) -> Recheck:
    """Independent re-check of a :func:`certify_linear` certificate (see the module docstring).

    *norms* (validated l1 bounds of the loop's channels) are recomputed unless given.
    """
    model = loop_model(problem.loop)
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if not same_model(cert, model):
        return Recheck.failed(CHECK_FAILED, "the stored state-space data are not the loop's")
    claims = dict(cert.details.get("l1", {}))
    if set(claims) != {"yd"} or cert.bound is None:
        return Recheck.failed(NOT_APPLICABLE, "the certificate has no l1 claim")
    held, _ = claims_hold(
        claims, norms, model, problem.horizon, for_all_t=bool(cert.details.get("for_all_t"))
    )
    if not held.ok:
        return held
    dbar = float(cert.details.get("dbar", np.nan))
    if dbar != problem.dbar:
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another dbar")
    if not arb(cert.bound) >= arb(dbar) * arb(float(claims["yd"])):
        return Recheck.failed(CHECK_FAILED, "the bound is below dbar times the l1 claim")
    return Recheck(ok=True, status=PASSED)
