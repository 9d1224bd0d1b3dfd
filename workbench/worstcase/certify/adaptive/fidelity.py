r"""Proofs that the exact adaptive model is the loop it certifies.

:func:`model_matches` proves the loop's CasADi right-hand side equal to the model of
:func:`~workbench.worstcase.certify.adaptive.model.build_model` (an identity of polynomials over
the rationals, the tanh compensator matched node for node); :func:`centre_matches` proves the
loop frozen at another centre the exact shift of the frozen loop at :math:`\theta(0)`, so that
the first proof covers it too. Neither evaluates anything at sample points.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

# the parts through the model module: the proof is always about the parts build_model uses
from workbench.worstcase.certify.adaptive import model as _model
from workbench.worstcase.certify.adaptive.model import _Parts, _q, qarray
from workbench.worstcase.certify.certificate import CHECK_FAILED, NOT_APPLICABLE, Failed

__all__ = ["centre_matches", "model_matches"]


def centre_matches(loop: Any, centre: np.ndarray) -> Failed | None:
    r"""None when the parts frozen at *centre* are exactly those at :math:`\theta(0)` moved by
    :math:`B_v(\theta_c - \theta(0))^T C_w` (so that :func:`model_matches`, which proves the
    loop equal to the parts at :math:`\theta(0)`, covers the model at *centre* too); else why
    not. Exact rational comparison of every entry."""
    base, moved = _model._parts(loop), _model._parts(loop, centre)
    if isinstance(base, Failed):
        return base
    if isinstance(moved, Failed):
        return moved
    shift = qarray(centre) - qarray(loop.setup["controller"]["theta0"])
    want = base.A0 + np.outer(base.Bv, shift @ base.Cw)
    same = all(a == b for a, b in zip(np.ravel(moved.A0), np.ravel(want), strict=True))
    others = all(
        np.array_equal(getattr(moved, f), getattr(base, f))
        for f in ("Bd", "Bv", "Bs", "Cy", "Cs", "Cphi", "Cw")
    )
    if not (same and others):
        return Failed(CHECK_FAILED, "the loop frozen at the centre is not the shifted frozen loop")
    return None


def model_matches(loop: Any, parts: _Parts | None = None) -> Failed | None:
    r"""None when the loop's right-hand side is proven to be the model; else why not.

    The proof has two steps, neither of which evaluates anything at sample points.

    1. *Polynomial part.* With the compensator's output ``v`` left free
       (``loop.compensator``; ``loop.rhs`` itself for ``mrac``), the loop's ``xdot``, ``y``
       and ``s`` are polynomials in the state, ``d`` and ``v`` (degree 3: the term
       :math:`\varphi^T\Gamma\varphi\,e_1` of eq 30). Its CasADi graph is replayed over
       :math:`\mathbb{Q}[x, d, v]`
       (:func:`~workbench.worstcase.certify.graph_polynomial.graph_polynomials`)
       with ``r = 0``, ``on = 1`` and the reference-model states at 0, and every coefficient is
       compared with the polynomial the exact parts of :func:`build_model` give:
       :math:`\dot z = A_0 z + B_d d + B_v(\tilde\theta^T w - \mathrm{sgn}(\rho^*)
       \varphi^T\Gamma\varphi\,y) + B_s v`,
       :math:`\dot\theta = -\mathrm{sgn}(\rho^*)\Gamma y\varphi`,
       :math:`\dot x_m = 0`, :math:`y = C_y z`, :math:`s = C_s z`. Equal coefficients are equal
       functions, so this is an identity, not a test. :math:`\dot x_m = 0` on
       :math:`x_m = 0` makes that set invariant, so the loop started at rest stays on it.
    2. *The compensator* (SMC loops): ``loop.rhs`` is shown, expression for expression, to be
       the free graph closed by :math:`v = -\eta\tanh(a s)` with the setup's ``eta`` and ``a``
       (:func:`~workbench.worstcase.certify.fixed_smc.small_gain.loop_compensator_matches`).
       ``tanh`` is not polynomial, so this step is structural: both graphs are built from the
       same nodes. The model uses the same law, with ``eta`` and ``a`` the exact values of the
       same doubles; the certificate's sector bound on ``tanh`` is proven separately.

    *parts* (for tests): the exact parts to compare with, default the model's parts of the loop
    (those :func:`~workbench.worstcase.certify.adaptive.model.build_model` uses).
    """
    from workbench.worstcase.certify import graph_polynomial as gp

    if parts is None:
        got = _model._parts(loop)
        if isinstance(got, Failed):
            return got
        parts = got
    ctrl = loop.setup["controller"]
    smc = bool(ctrl["smc"]["enabled"])
    fn = loop.compensator if smc else loop.rhs
    if fn is None:
        return Failed(NOT_APPLICABLE, "the SMC loop has no free compensator graph to compare")
    if smc:
        from workbench.worstcase.certify.fixed_smc.small_gain import loop_compensator_matches

        closed = loop_compensator_matches(loop)
        if closed is not None:
            return closed
    n = loop.n_states
    labels = list(loop.state_labels)
    th = loop.theta_slice()
    in_model = set(parts.loop_index) | set(range(th.start, th.stop))
    xs = [gp.var(j) if j in in_model else {} for j in range(n)]
    d, v = gp.var(n), gp.var(n + 1)
    inputs = {0: xs, 1: [d], 2: [gp.const(0)], 3: [gp.const(1)]}
    if smc:
        inputs[4] = [v]
    try:
        outs = gp.graph_polynomials(fn, inputs)
    except gp.NotPolynomial as exc:
        return Failed(NOT_APPLICABLE, f"the loop's free graph is not polynomial ({exc})")
    names = fn.name_out()
    z = [xs[j] for j in parts.loop_index]
    y = gp.linear(parts.Cy, z)
    phi = [gp.linear(row, z) for row in parts.Cphi]
    w = [gp.linear(row, z) for row in parts.Cw]
    sign = Fraction(int(ctrl["sign_rho"]))
    gamma = [_q(g) for g in ctrl["gamma"]]
    theta0 = [_q(t) for t in ctrl["theta0"]]
    excursion: gp.Poly = {}
    for i, wi in enumerate(w):
        excursion = gp.add(excursion, gp.mul(gp.add(xs[th.start + i], gp.const(theta0[i]), -1), wi))
    weighted: gp.Poly = {}
    for i, p in enumerate(phi):
        weighted = gp.add(weighted, gp.scale(gp.mul(p, p), gamma[i]))
    vv = gp.add(excursion, gp.scale(gp.mul(weighted, y), sign), -1)
    want: list[gp.Poly] = [{} for _ in range(n)]
    for k, j in enumerate(parts.loop_index):
        row = gp.linear(parts.A0[k], z)
        row = gp.add(row, gp.scale(d, parts.Bd[k]))
        row = gp.add(row, gp.scale(vv, parts.Bv[k]))
        if smc:
            row = gp.add(row, gp.scale(v, parts.Bs[k]))
        want[j] = row
    for i in range(th.stop - th.start):
        want[th.start + i] = gp.scale(gp.mul(y, phi[i]), -sign * gamma[i])
    checks = [("xdot", want), ("y", [y])]
    if smc:
        checks.append(("s", [gp.linear(parts.Cs, z)]))
    for key, expected in checks:
        real = outs[names.index(key)]
        for j, (a_, b_) in enumerate(zip(real, expected, strict=True)):
            if not gp.same(a_, b_):
                what = f"d{labels[j]}/dt" if key == "xdot" else key
                return Failed(
                    CHECK_FAILED,
                    f"the model is not the loop's right-hand side: {what} differs "
                    "(exact polynomial comparison)",
                )
    return None
