r"""Certified peak bound of ``fixed_smc``: loop transformation and a finite-horizon small gain.

With theta frozen the loop is linear apart from the compensator :math:`v = -\eta \tanh(a s)`,
:math:`s` linear in the state (:attr:`~workbench.control.loop.ClosedLoop.compensator`):

.. math::

    \dot x = A x + b_d d + b_v v, \quad y = c_y x, \quad s = c_s x.

For :math:`c \in [0, 1]` write :math:`v = -c k s + r(s)`, :math:`k = \eta a`,
:math:`r(s) = c k s - \eta \tanh(a s)`; on :math:`|s| \le S`,
:math:`|r| \le \rho(S) = \max_{|s| \le S} |r(s)|`, reached at :math:`S` or at the critical point
:math:`s_c = \operatorname{atanh}\sqrt{1 - c} / a` (:mod:`workbench.worstcase.certify.sector`).
The transformed loop
:math:`A_c = A - c k b_v c_s` driven by ``d`` and ``r`` has l1 norms :math:`N_{sd}, N_{sr},
N_{yd}, N_{yr}` over :math:`[0, T]`. If :math:`\Phi(\bar S) = \bar d N_{sd} + \rho(\bar S) N_{sr}
< \bar S`, then :math:`|s(t)| < \bar S` on :math:`[0, T]`: :math:`s(0) = 0`, :math:`s` is
continuous, and at a first time with :math:`\sup_{\tau \le t} |s| = \bar S` the convolution
bound would give :math:`\bar S \le \Phi(\bar S)`. Hence

.. math::

    |y(t)| \le \bar d N_{yd} + \rho(\bar S) N_{yr}, \qquad t \le T.

:math:`\bar S` is just above the least fixed point of :math:`\Phi` (iterated from 0); the
factor :math:`c` is chosen by a floating-point scan, and only the chosen one is validated: the
four norms by :func:`~workbench.worstcase.validated.l1.l1_upper` (over :math:`[0, \infty)` by
:func:`~workbench.worstcase.validated.tail.l1_infinite` for a bound on every :math:`t \ge 0`:
the first-exit argument holds on every :math:`[0, t]`), :math:`\rho` and the inequalities
in arb balls (:func:`recheck_small_gain`).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb

from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    NOT_APPLICABLE,
    PASSED,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.certify.iteration import least_fixed_point
from workbench.worstcase.certify.linear import (
    ASSUMPTIONS,
    claims_hold,
    loop_model,
    model_arrays,
    same_model,
)
from workbench.worstcase.certify.sector import rho_ball, rho_float
from workbench.worstcase.linear.affine import AffineModel
from workbench.worstcase.validated.l1 import L1Bound, float_up, l1_float
from workbench.worstcase.validated.tail import validated_l1

METHOD = "small-gain"
SMC_ASSUMPTIONS = (
    *ASSUMPTIONS,
    "compensator v = -eta tanh(a s) with s linear in the state, no direct feed-through into s "
    "(the loop's expression graph is proven to be its linear part closed by that law)",
)
C_GRID = tuple(np.linspace(0.0, 1.0, 21))


def _smc(problem: Any) -> tuple[float, float]:
    smc = problem.loop.setup["controller"]["smc"]
    return float(smc["eta"]), float(smc["a"])


def compensator_matches(problem: Any) -> Failed | None:
    """None when ``loop.rhs`` is, expression for expression, the compensator ODE at
    :math:`v = -\\eta \\tanh(a s)` (a structural proof on the CasADi graphs); else why not."""
    return loop_compensator_matches(problem.loop)


def loop_compensator_matches(loop: Any) -> Failed | None:
    """:func:`compensator_matches` for a loop: ``loop.rhs`` is ``loop.compensator`` closed by
    :math:`v = -\\eta \\tanh(a s)` with the setup's ``eta`` and ``a``, or why not."""
    import casadi as ca

    from workbench.control.smc import smc_control

    smc = loop.setup["controller"]["smc"]
    eta, a = float(smc["eta"]), float(smc["a"])
    if loop.compensator is None:
        return Failed(NOT_APPLICABLE, "the loop has no free compensator graph")
    n = int(loop.rhs.size1_in(0))
    x, d = ca.SX.sym("x", n), ca.SX.sym("d")
    free = loop.compensator(x=x, d=d, r=0.0, on=1.0, v=0.0)
    law = smc_control(ca.SX(free["s"]), eta, a)
    closed = loop.compensator(x=x, d=d, r=0.0, on=1.0, v=law)
    real = loop.rhs(x=x, d=d, r=0.0, on=1.0)
    for key in ("xdot", "y"):
        a_, b_ = ca.SX(real[key]), ca.SX(closed[key])
        if a_.shape != b_.shape or not all(
            ca.is_equal(a_[i], b_[i], 10_000) for i in range(a_.numel())
        ):
            return Failed(
                NOT_APPLICABLE, "the loop is not its linear part closed by v = -eta tanh(a s)"
            )
    return None


def sector_c(c: float, eta: float, a: float) -> Fraction:
    """The exact factor whose product with ``eta a`` is the float gain ``g = c fl(eta a)`` that
    :func:`transformed` moves into the loop, so that ``rho(S)`` bounds the remainder
    ``g s - eta tanh(a s)`` of that very split (not of ``c eta a s``, a rounding away)."""
    k = Fraction(eta) * Fraction(a)
    return Fraction(c * (eta * a)) / k if k else Fraction(c)  # no compensator: any c is exact


def transformed(model: AffineModel, c: float, k: float) -> dict[str, tuple[Any, ...]]:
    """The four channels ``(A_c, b, c, d)`` of the loop with ``-c k s`` moved into it.

    The gain is the float ``g = c k``; its sector remainder is bounded with
    :func:`sector_c` (the exact ``g / (eta a)``).
    """
    A, B, C, D = model.A, model.B, model.C, model.D
    iy, is_ = model.outputs.index("y"), model.outputs.index("s")
    jd, jv = model.inputs.index("d"), model.inputs.index("v")
    bd, bv = B[:, [jd]], B[:, [jv]]
    cy, cs = C[[iy], :], C[[is_], :]
    g = c * k
    Ac = A - g * bv @ cs
    bd_c = bd - g * bv * D[is_, jd]
    cy_c = cy - g * D[iy, jv] * cs
    dyd = D[iy, jd] - g * D[iy, jv] * D[is_, jd]
    return {
        "yd": (Ac, bd_c, cy_c, dyd),
        "yr": (Ac, bv, cy_c, D[iy, jv]),
        "sd": (Ac, bd_c, cs, D[is_, jd]),
        "sr": (Ac, bv, cs, 0.0),
    }


def unique_norms(channels: dict[str, tuple[Any, ...]], norm: Any) -> dict[str, Any]:
    """*norm* of every channel, computed once per distinct channel (d and v often coincide)."""
    out: dict[str, Any] = {}
    for key, ch in channels.items():
        same = next(
            (
                k
                for k in out
                if all(
                    np.array_equal(np.asarray(x), np.asarray(y))
                    for x, y in zip(channels[k], ch, strict=True)
                )
            ),
            None,
        )
        out[key] = out[same] if same is not None else norm(ch)
    return out


def fixed_point(
    norms: dict[str, float], dbar: float, c: float, eta: float, a: float, *, limit: int = 500
) -> tuple[float | None, list[float]]:
    """Least fixed point of ``S = dbar N_sd + rho(S) N_sr`` (iterated from 0), or None.

    Also returns every iterate, from 0
    (:func:`~workbench.worstcase.certify.iteration.least_fixed_point`).
    """
    iterates = [0.0]

    def step(S: float) -> tuple[float, None]:
        nxt = dbar * norms["sd"] + rho_float(S, c, eta, a) * norms["sr"]
        iterates.append(nxt)
        return nxt, None

    got = least_fixed_point(
        step,
        0.0,
        limit=limit,
        escaped=lambda nxt: not math.isfinite(nxt) or nxt > 1e12,
        converged=lambda nxt, S: abs(nxt - S) <= 1e-13 * max(1.0, nxt),
    )
    return got.point, iterates


def _float_bound(
    model: AffineModel, c: float, dbar: float, eta: float, a: float, T: float
) -> float:
    norms = unique_norms(transformed(model, c, eta * a), lambda ch: l1_float(*ch, horizon=T))
    S, _ = fixed_point(norms, dbar, c, eta, a)
    if S is None:
        return math.inf
    return dbar * norms["yd"] + rho_float(S * (1 + 1e-9), c, eta, a) * norms["yr"]


def scan_c(model: AffineModel, dbar: float, eta: float, a: float, T: float) -> tuple[float, dict]:
    """The factor ``c`` with the smallest floating-point bound (grid, then golden section)."""
    values = {float(c): _float_bound(model, float(c), dbar, eta, a, T) for c in C_GRID}
    best = min(values, key=lambda c: values[c])
    lo, hi = max(0.0, best - 0.05), min(1.0, best + 0.05)
    ratio = (math.sqrt(5) - 1) / 2
    for _ in range(12):
        m1, m2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        f1 = values.setdefault(m1, _float_bound(model, m1, dbar, eta, a, T))
        f2 = values.setdefault(m2, _float_bound(model, m2, dbar, eta, a, T))
        if f1 <= f2:
            hi = m2
        else:
            lo = m1
    best = min(values, key=lambda c: values[c])
    return best, values


def certify_small_gain(problem: Any, *, for_all_t: bool = False) -> BoundCertificate:
    """The small-gain bound of a ``fixed_smc`` loop (see the module docstring).

    With *for_all_t* the four l1 norms are taken over ``[0, inf)``
    (:func:`~workbench.worstcase.validated.tail.l1_infinite`): the first-exit argument then holds
    on every ``[0, t]``, so the bound holds for all ``t >= 0`` (``details.for_all_t``). The
    factor ``c`` is still chosen on the problem's horizon (a float heuristic, never trusted).
    """
    model = loop_model(problem.loop, inputs=("d", "v"), outputs=("y", "s"))
    if isinstance(model, Failed):
        return BoundCertificate.none(METHOD, model.reason)
    is_, jv = model.outputs.index("s"), model.inputs.index("v")
    if model.D[is_, jv] != 0:
        return BoundCertificate.none(METHOD, "the sliding variable s depends directly on v")
    mismatch = compensator_matches(problem)
    if mismatch is not None:
        return BoundCertificate.none(METHOD, mismatch.reason)
    eta, a = _smc(problem)
    dbar, T = problem.dbar, problem.horizon
    c, scan = scan_c(model, dbar, eta, a, T)
    if not math.isfinite(scan[c]):
        return BoundCertificate.none(
            METHOD, "the small-gain fixed point does not close for any c in [0, 1]"
        )
    norms = unique_norms(
        transformed(model, c, eta * a),
        lambda ch: validated_l1(*ch, horizon=T, for_all_t=for_all_t),
    )
    for key, n in norms.items():
        if n.upper is None:
            return BoundCertificate.none(METHOD, f"l1 norm {key} not validated: {n.reason}")
    claims = {key: float(n.upper) for key, n in norms.items() if n.upper is not None}
    S, iterates = fixed_point(claims, dbar, c, eta, a)
    if S is None:
        return BoundCertificate.none(METHOD, "the small-gain fixed point does not close")
    S_bar = math.nextafter(S * (1 + 1e-9), math.inf)
    rho = rho_ball(arb(S_bar), sector_c(c, eta, a), eta, a)
    bound = float_up(arb(dbar) * arb(claims["yd"]) + rho * arb(claims["yr"]))
    if not math.isfinite(bound):
        return BoundCertificate.none(METHOD, "the small-gain bound is not finite")
    cert = BoundCertificate(
        bound=bound,
        certified=False,
        method=METHOD,
        assumptions=SMC_ASSUMPTIONS,
        candidates={METHOD: bound},
        arrays={**model_arrays(model), "fixed_point_iterates": np.asarray(iterates, float)},
        details={
            "l1": claims,
            "l1_lower": {key: n.lower for key, n in norms.items()},
            "c": c,
            "S_bar": S_bar,
            "eta": eta,
            "a": a,
            "dbar": dbar,
            "horizon_s": None if for_all_t else T,
            **(
                {
                    "for_all_t": True,
                    "finite_horizon_s": max(
                        float(n.details.get("finite_horizon_s", T)) for n in norms.values()
                    ),
                }
                if for_all_t
                else {}
            ),
            "c_scan": {
                f"{k:.6f}": (v if math.isfinite(v) else None) for k, v in sorted(scan.items())
            },
            "states": list(model.states),
        },
    )
    check = recheck_small_gain(cert, problem, norms=norms)
    if check.ok:
        from dataclasses import replace

        return replace(cert, certified=True)
    return BoundCertificate.none(
        METHOD, f"re-check failed: {check.reason}", candidates={METHOD: None}
    )


def recheck_small_gain(
    cert: BoundCertificate, problem: Any, *, norms: dict[str, L1Bound] | None = None
) -> Recheck:
    """Independent re-check of a small-gain certificate in ball arithmetic.

    The stored model must be the loop's; each claimed l1 norm of the transformed loop at the
    stored ``c`` at least its validated upper bound (recomputed unless *norms* are given);
    :math:`\\Phi(\\bar S) < \\bar S` and the bound at least
    :math:`\\bar d N_{yd} + \\rho(\\bar S) N_{yr}`, in arb.
    """
    model = loop_model(problem.loop, inputs=("d", "v"), outputs=("y", "s"))
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if not same_model(cert, model):
        return Recheck.failed(CHECK_FAILED, "the stored state-space data are not the loop's")
    mismatch = compensator_matches(problem)
    if mismatch is not None:
        return Recheck.failed(mismatch.status, mismatch.reason)
    det = cert.details
    eta, a = _smc(problem)
    if det.get("eta") != eta or det.get("a") != a or det.get("dbar") != problem.dbar:
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another eta, a or dbar")
    c = float(det.get("c", -1.0))
    if not 0.0 <= c <= 1.0 or cert.bound is None:
        return Recheck.failed(NOT_APPLICABLE, "the certificate has no c in [0, 1] or no bound")
    claims = dict(det.get("l1", {}))
    if set(claims) != {"yd", "yr", "sd", "sr"}:
        return Recheck.failed(NOT_APPLICABLE, "the certificate lacks an l1 claim")
    for_all_t = bool(det.get("for_all_t"))
    if norms is None:
        norms = unique_norms(
            transformed(model, c, eta * a),
            lambda ch: validated_l1(*ch, horizon=problem.horizon, for_all_t=for_all_t),
        )
    held, _ = claims_hold(claims, norms, model, problem.horizon, for_all_t=for_all_t)
    if not held.ok:
        return held
    S_bar = arb(float(det["S_bar"]))
    rho = rho_ball(S_bar, sector_c(c, eta, a), eta, a)
    phi = arb(problem.dbar) * arb(float(claims["sd"])) + rho * arb(float(claims["sr"]))
    if not phi < S_bar:
        return Recheck.failed(
            CHECK_FAILED, "the small-gain inequality Phi(S) < S does not hold at the stored S"
        )
    y = arb(problem.dbar) * arb(float(claims["yd"])) + rho * arb(float(claims["yr"]))
    if not arb(cert.bound) >= y:
        return Recheck.failed(CHECK_FAILED, "the bound is below dbar N_yd + rho(S) N_yr")
    return Recheck(ok=True, status=PASSED)
