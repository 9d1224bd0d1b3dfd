r"""Exact re-check of a KYP certificate over the rationals.

Every float of ``A``, ``B``, ``C`` and of the solver's ``P`` is the rational number it
represents. ``P`` is corrected exactly onto :math:`P B = C` (the symmetric minimum-norm
correction of :func:`~workbench.verify.realisation.project_equality`, in fractions), then
:math:`P \succ 0` and :math:`Q = -(P A + A^T P) \succ 0` (or :math:`\succeq 0`) are decided by
symmetric Gaussian elimination: a symmetric matrix is positive definite iff every pivot is
positive, and positive semidefinite iff every pivot is non-negative and a zero pivot has a zero
remaining row.

The arithmetic is python-flint's exact rationals in C (:class:`flint.fmpq_mat`): :func:`qmat`
takes every float as the rational it is, and :func:`definiteness` first clears the denominators
(a positive scaling keeps the inertia) and runs flint's fraction-free LU on the integer matrix.
When it needs no row exchange and no pivot is zero, its diagonal holds the leading principal
minors :math:`d_k`, the elimination's pivots are :math:`d_k / d_{k-1}`, and the verdict is read
off their signs; otherwise (a zero leading minor) the elimination above runs on flint rationals.
Both give exactly the verdict of the elimination over :mod:`fractions`, only faster.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
from flint import fmpq, fmpq_mat, fmpz

Matrix = list[list[Fraction]]


def rationals(M: np.ndarray) -> Matrix:
    """*M* as rows of exact Fractions (every float taken as the rational it is)."""
    return [[Fraction(float(v)) for v in row] for row in np.atleast_2d(M)]


def qnum(v: Any) -> fmpq:
    """One exact number (float, int, Fraction, fmpz or fmpq) as a flint rational, exactly."""
    if isinstance(v, fmpq):
        return v
    if isinstance(v, fmpz):
        return fmpq(v)
    if isinstance(v, Fraction):
        return fmpq(v.numerator, v.denominator)
    if isinstance(v, int | np.integer):
        return fmpq(int(v))
    num, den = float(v).as_integer_ratio()
    return fmpq(num, den)


def qmat(M: Any) -> fmpq_mat:
    """*M* (a float or object array, or a list of rows) as an exact :class:`flint.fmpq_mat`.

    Floats are taken as the rationals they are, Fractions exactly; a 1-d input is a column.
    """
    if isinstance(M, fmpq_mat):
        return M
    if isinstance(M, np.ndarray) and M.ndim == 1:
        M = M.reshape(-1, 1)
    rows = [list(row) for row in M]
    n = len(rows)
    m = len(rows[0]) if n else 0
    return fmpq_mat(n, m, [qnum(v) for row in rows for v in row])


def sym(M: fmpq_mat) -> fmpq_mat:
    """The symmetric part :math:`(M + M^T)/2`, exactly."""
    return (M + M.transpose()) / 2


def _eliminate(a: list[list[Any]]) -> str:
    """The symmetric Gaussian elimination of the module docstring on exact rows (in place)."""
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


def definiteness(M: Matrix | fmpq_mat | np.ndarray) -> str:
    """``"pd"``, ``"psd"`` or ``"indefinite"`` for a symmetric rational matrix.

    *M* is a list of rows (Fractions, ints or floats, each taken exactly), an object or float
    array, or a :class:`flint.fmpq_mat`.
    """
    q = qmat(M)
    n = q.nrows()
    if n == 0:
        return "pd"
    num, _den = q.numer_denom()  # num / den with den > 0: the same inertia
    perm, _L, _D, U = num.fflu()
    identity = all(perm[i, j] == (1 if i == j else 0) for i in range(n) for j in range(n))
    if identity and all(U[k, k] != 0 for k in range(n)):
        # U[k, k] are the leading principal minors; the pivots are their ratios
        prev = fmpz(1)
        for k in range(n):
            if (U[k, k] > 0) != (prev > 0):
                return "indefinite"
            prev = U[k, k]
        return "pd"
    return _eliminate([[q[i, j] for j in range(n)] for i in range(n)])


def _corrected(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray
) -> tuple[Matrix, Matrix, Matrix, bool]:
    """``(A, P, Q)`` as rationals, P corrected exactly onto P B = C, and whether it holds."""
    n = A.shape[0]
    Af, Pf = rationals(A), rationals(0.5 * (P + P.T))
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
    return Af, Pf, Q, eq


def exact_check(A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray) -> dict[str, Any]:
    """Decide P > 0, Q = -(PA + A^T P) definiteness and P B = C exactly (after an exact fix).

    Returns ``{"P": "pd"|"psd"|"indefinite", "Q": ..., "equality_exact": bool}``.
    """
    _, Pf, Q, eq = _corrected(A, B, C, P)
    return {"P": definiteness(Pf), "Q": definiteness(Q), "equality_exact": eq}


def _norm_bound(M: Matrix) -> Fraction:
    """A rational upper bound on the spectral norm: max(||M||_1, ||M||_inf)."""
    rows = max(sum((abs(v) for v in row), Fraction(0)) for row in M)
    cols = max(sum((abs(M[i][j]) for i in range(len(M))), Fraction(0)) for j in range(len(M[0])))
    return max(rows, cols)


def _shifted(M: Matrix, shift: Fraction) -> Matrix:
    return [[v - (shift if i == j else 0) for j, v in enumerate(row)] for i, row in enumerate(M)]


def exact_margin(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray, candidate: float, tries: int = 12
) -> dict[str, Any]:
    r"""A strict KYP margin proven over the rationals: the largest of ``candidate / 2^k`` with

    .. math::

        P \succeq m\, \bar p\, I, \qquad -(P A + A^T P) \succeq m\, \bar p\, \bar a\, I,
        \qquad P B = C,

    where :math:`\bar p \ge \|P\|_2` and :math:`\bar a \ge \|A\|_2` are rational bounds
    (:math:`\max(\|\cdot\|_1, \|\cdot\|_\infty)`), P corrected exactly onto
    :math:`P B = C`. Then :math:`\lambda_{min}(P)/\|P\| \ge m` and
    :math:`\lambda_{min}(Q)/(\|P\|\|A\|) \ge m`: the relative margin of
    :func:`workbench.verify.lmi.recheck` is at least ``m``. ``margin`` is None when no
    ``m > 0`` passes (or ``candidate <= 0``).
    """
    Af, Pf, Q, eq = _corrected(A, B, C, P)
    out: dict[str, Any] = {"margin": None, "equality_exact": eq, "tries": 0}
    if not eq or not candidate > 0:
        return out
    pbar, abar = _norm_bound(Pf), _norm_bound(Af)
    m = Fraction(float(candidate))
    for k in range(tries):
        out["tries"] = k + 1
        if (
            definiteness(_shifted(Pf, m * pbar)) != "indefinite"
            and definiteness(_shifted(Q, m * pbar * abar)) != "indefinite"
        ):
            out["margin"] = float(m)
            out["margin_exact"] = str(m)
            return out
        m /= 2
    return out
