r"""Exact re-check of a KYP certificate over the rationals.

Every float of ``A``, ``B``, ``C`` and of the solver's ``P`` is the rational number it
represents. ``P`` is corrected exactly onto :math:`P B = C` (the symmetric minimum-norm
correction of :func:`~workbench.verify.realisation.project_equality`, in fractions), then
:math:`P \succ 0` and :math:`Q = -(P A + A^T P) \succ 0` (or :math:`\succeq 0`) are decided by
symmetric Gaussian elimination: a symmetric matrix is positive definite iff every pivot is
positive, and positive semidefinite iff every pivot is non-negative and a zero pivot has a zero
remaining row.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

Matrix = list[list[Fraction]]


def _frac(M: np.ndarray) -> Matrix:
    return [[Fraction(float(v)) for v in row] for row in np.atleast_2d(M)]


def definiteness(M: Matrix) -> str:
    """``"pd"``, ``"psd"`` or ``"indefinite"`` for a symmetric rational matrix."""
    a = [row[:] for row in M]
    n = len(a)
    zero_pivot = False
    for k in range(n):
        p = a[k][k]
        if p < 0:
            return "indefinite"
        if p == 0:
            if any(a[k][j] != 0 for j in range(k + 1, n)):
                return "indefinite"
            zero_pivot = True
            continue
        for i in range(k + 1, n):
            f = a[i][k] / p
            if f:
                for j in range(k, n):
                    a[i][j] -= f * a[k][j]
    return "psd" if zero_pivot else "pd"


def exact_check(A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray) -> dict[str, Any]:
    """Decide P > 0, Q = -(PA + A^T P) definiteness and P B = C exactly (after an exact fix).

    Returns ``{"P": "pd"|"psd"|"indefinite", "Q": ..., "equality_exact": bool}``.
    """
    n = A.shape[0]
    Af, Pf = _frac(A), _frac(0.5 * (P + P.T))
    b = [Fraction(float(v)) for v in np.ravel(B)]
    c = [Fraction(float(v)) for v in np.ravel(C)]
    Pf = [[(Pf[i][j] + Pf[j][i]) / 2 for j in range(n)] for i in range(n)]
    r = [c[i] - sum(Pf[i][j] * b[j] for j in range(n)) for i in range(n)]
    bb = sum(x * x for x in b)
    if bb:
        br = sum(b[i] * r[i] for i in range(n))
        for i in range(n):
            for j in range(n):
                Pf[i][j] += (r[i] * b[j] + b[i] * r[j]) / bb - br * b[i] * b[j] / (bb * bb)
    eq = all(sum(Pf[i][j] * b[j] for j in range(n)) == c[i] for i in range(n))
    PA = [
        [sum((Pf[i][k] * Af[k][j] for k in range(n)), Fraction(0)) for j in range(n)]
        for i in range(n)
    ]
    Q = [[-(PA[i][j] + PA[j][i]) for j in range(n)] for i in range(n)]
    return {"P": definiteness(Pf), "Q": definiteness(Q), "equality_exact": eq}
