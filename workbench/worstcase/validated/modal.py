r"""Ball enclosures of an impulse response from a certified diagonalisation of its state matrix.

When the eigenvalues of ``A`` are simple, FLINT's ``acb_mat_eig_simple`` (the van der Hoeven
and Mourrain method, through ``acb_mat.eig``) gives complex balls :math:`\lambda_i` and ``R``
that contain the exact eigenvalues and a matrix ``R*`` of exact right eigenvectors; the ball
inverse ``L`` of ``R`` (``acb_mat.inv``, which fails unless every member of ``R`` is
invertible) contains ``L* = R*^{-1}``. Then

.. math::

    h(t) = C e^{At} B = C R^* e^{\Lambda^* t} L^* B = \sum_i g_i e^{\lambda_i t},
    \qquad g_i = (C R)_i (L B)_i,

evaluated in ball arithmetic, encloses the exact response (the balls contain the exact members,
and ball arithmetic encloses every combination of members). :class:`ModalResponse` gives the
same enclosures as :class:`~workbench.worstcase.validated.enclosures.Response`, from this sum:

- a point value of :math:`h^{(j)}(t) = \mathrm{Re} \sum_i g_i \lambda_i^j e^{\lambda_i t}`
  (the sum is real, so its real part's ball contains it);
- over a piece :math:`[m - r, m + r]`, the Taylor model
  :math:`\sum_{k < K} h^{(j+k)}(m) \tau^k / k! + R_K` with the Lagrange remainder
  :math:`|R_K| \le e^{\sigma r} \sum_i |g_i| |\lambda_i|^{j+K} |e^{\lambda_i m}|
  r^K / K!`, :math:`\sigma = \max_i |\mathrm{Re}\,\lambda_i|` (as :math:`|e^{\lambda_i (m +
  \tau)}| \le |e^{\lambda_i m}| e^{|\mathrm{Re}\,\lambda_i| |\tau|}`), ``K`` the
  :data:`~workbench.worstcase.validated.enclosures.TAYLOR_ORDER` of the flow-based model;
- the primitive :math:`F(t) = \int_0^t h = \mathrm{Re} \sum_i g_i (e^{\lambda_i t} - 1) /
  \lambda_i`.

A point costs ``n`` complex exponentials instead of the flow's chain of ball matrix products,
so a partition takes a fraction of the time. Where the eigenvalues cannot be isolated (a
repeated or defective eigenvalue, a ball around 0) or the balls are wide, :func:`modal_response`
returns None and the caller keeps the flow-based enclosures. Both are proven; they differ only in
the radii of their balls.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np
from flint import acb, acb_mat, acb_poly, arb, arb_mat, ctx

from workbench.runtime.lru import kept
from workbench.worstcase.validated.enclosures import TAYLOR_ORDER, _matrix_key

__all__ = ["KEPT_DIAGONALS", "MAX_RELATIVE_RADIUS", "ModalResponse", "modal_response"]

#: A diagonalisation is used only when every ``g_i`` and eigenvalue is known to this relative
#: accuracy (2^-50 of the largest ``|g_i|``, resp. of ``|lambda_i|``): wider balls would
#: weaken the sign proofs; the flow-based enclosures are then used instead.
MAX_RELATIVE_RADIUS = 2.0**-50
#: Ball diagonalisations kept per process by the floats of ``A`` and the precision, most
#: recently used last: the channels of one reduced state matrix diagonalise it once, and get the
#: balls they would compute alone.
KEPT_DIAGONALS = 16
_DIAGONALS: OrderedDict[tuple[Any, ...], tuple[list[acb], acb_mat, acb_mat] | tuple[()]] = (
    OrderedDict()
)
_UNIT = arb(0, 1)  # the ball [-1, 1]


class ModalResponse:
    r"""Ball data of :math:`h(t) = \sum_i g_i e^{\lambda_i t}` (see the module documentation)
    with the interface of :class:`~workbench.worstcase.validated.enclosures.Response`:
    :meth:`value`, :meth:`enclose`, :meth:`primitive` (each point's exponentials cached)."""

    def __init__(self, lam: list[acb], g: list[acb]) -> None:
        self.n = len(lam)
        self.lam = lam
        rows = [g]  # g_i lambda_i^j for j <= 1 + K: the derivatives of orders 0 and 1 need them
        for _ in range(TAYLOR_ORDER + 1):
            rows.append([c * lm for c, lm in zip(rows[-1], lam, strict=True)])
        self.rows = [acb_mat([row]) for row in rows]
        #: for orders 0 and 1, the rows ``order + k`` divided by ``k!`` (``k < K``), stacked: the
        #: Taylor coefficients of a piece are one product
        self.stacked = [
            acb_mat([[c / math.factorial(k) for c in rows[order + k]] for k in range(TAYLOR_ORDER)])
            for order in range(2)
        ]
        #: ``|g_i lambda_i^(order + K)|``, a row per order: the remainder's coefficients
        self.top = [arb_mat([[abs(c) for c in rows[order + TAYLOR_ORDER]]]) for order in range(2)]
        #: the largest ``|Re lambda_i|`` (a ball whose upper end bounds each of them)
        self.sigma = max((abs(lm.real) for lm in lam), key=lambda x: float(x.upper()))
        self.integral = acb_mat([[c / lm for c, lm in zip(g, lam, strict=True)]])
        self._exp: dict[float, acb_mat] = {}
        self._abs: dict[float, arb_mat] = {}
        self._values: dict[tuple[float, int], arb] = {}

    def _exps(self, t: float) -> acb_mat:
        got = self._exp.get(t)
        if got is None:
            at = arb(t)
            got = self._exp[t] = acb_mat([[(lm * at).exp()] for lm in self.lam])
        return got

    def _sizes(self, t: float) -> arb_mat:
        """``|e^{lambda_i t}|`` as a column (cached per point)."""
        got = self._abs.get(t)
        if got is None:
            got = self._abs[t] = arb_mat([[abs(e)] for e in self._exps(t).entries()])
        return got

    def value(self, t: float, order: int = 0) -> arb:
        """Ball enclosure of the *order*-th derivative of ``h`` at the point *t* (cached)."""
        got = self._values.get((t, order))
        if got is None:
            got = self._values[(t, order)] = (self.rows[order] * self._exps(t))[0, 0].real
        return got

    def enclose(self, a: float, b: float, order: int = 0) -> arb:
        """Ball containing ``h^{(order)}(t)`` for every ``t`` in ``[a, b]`` (*order* 0 or 1)."""
        m = 0.5 * (a + b)
        r = math.nextafter(max(m - a, b - m), math.inf)
        exps = self._exps(m)
        # sum_k h^(order+k)(m) tau^k / k! over the ball tau = [-r, r], in one evaluation
        taylor = acb_poly((self.stacked[order] * exps).entries())(acb(arb(0, r))).real
        # sup over the piece of |h^(order+K)| <= sum_i |g_i lambda_i^(order+K)| |e^{lambda_i m}|
        # e^{|Re lambda_i| r}, and each |Re lambda_i| <= sigma
        rr = arb(r)
        sup = (self.top[order] * self._sizes(m))[0, 0] * (self.sigma * rr).exp()
        rem = sup * rr**TAYLOR_ORDER / math.factorial(TAYLOR_ORDER)
        return taylor + rem * _UNIT  # the remainder as the ball [-rem, rem]

    def primitive(self, t: float) -> arb:
        """Ball enclosure of ``F(t) = int_0^t h``."""
        at = arb(t)
        e = acb_mat([[(lm * at).expm1()] for lm in self.lam])
        return (self.integral * e)[0, 0].real


def _narrow(x: acb, scale: float) -> bool:
    """Whether the ball *x* is finite and its radius at most :data:`MAX_RELATIVE_RADIUS` times
    *scale*."""
    if not (x.real.is_finite() and x.imag.is_finite()):
        return False
    rad = float(x.real.rad()) + float(x.imag.rad())
    return rad <= MAX_RELATIVE_RADIUS * scale


def _diagonalise(A: np.ndarray) -> tuple[list[acb], acb_mat, acb_mat] | tuple[()]:
    """``(eigenvalues, R, L = R^-1)`` of the exact *A* as balls, or ``()`` where the eigenvalues
    cannot be isolated, one of them may be 0, one is wider than :data:`MAX_RELATIVE_RADIUS`
    allows, or ``R`` has a singular member."""
    M = acb_mat([[float(v) for v in row] for row in A])
    try:
        lam, R = M.eig(right=True)
        L = R.inv()
    except (ValueError, ArithmeticError):
        return ()
    for lm in lam:
        if lm.contains(0) or not _narrow(lm, float(abs(lm).mid())):
            return ()
    return list(lam), R, L


def modal_response(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> ModalResponse | None:
    """The :class:`ModalResponse` of ``C e^{At} B`` at the working precision, or None when the
    eigenvalues of ``A`` cannot be isolated, one of them may be 0, or the balls are wider than
    :data:`MAX_RELATIVE_RADIUS` allows (the caller then uses the flow-based enclosures).

    *A*, *B*, *C* are float arrays (``n x n``, ``n x 1``, ``1 x n``), each float taken as the
    exact number it represents.
    """
    n = A.shape[0]
    diagonal = kept(_DIAGONALS, (_matrix_key(A), ctx.prec), lambda: _diagonalise(A), KEPT_DIAGONALS)
    if not diagonal:
        return None
    lam, R, L = diagonal
    b = acb_mat([[float(v)] for v in B.ravel()])
    c = acb_mat([[float(v) for v in C.ravel()]])
    lb, cr = L * b, c * R
    g = [cr[0, i] * lb[i, 0] for i in range(n)]
    scale = max((float(abs(x).mid()) for x in g), default=0.0)
    if not all(_narrow(x, scale) for x in g):
        return None
    return ModalResponse(list(lam), g)
