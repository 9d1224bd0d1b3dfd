r"""The exact reachable subspace of a linear system started at rest, and the system on it.

:func:`~workbench.worstcase.certify.adaptive.model.build_model` uses it to keep only the states
of the adaptive loop's :math:`\zeta`-system that span the subspace its solutions from rest stay
in (the others are fixed rational combinations of them): every input-output map is the same,
and every storage LMI and validated norm of the certificates is smaller. Everything here is
exact rational arithmetic (python-flint).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
from flint import fmpq_mat

from workbench.verify.exact import qmat

__all__ = ["reachable_subspace", "restrict"]


def _fractions(M: Any) -> np.ndarray:
    """A flint rational matrix as an exact object array of Fractions."""
    out = np.empty((M.nrows(), M.ncols()), dtype=object)
    for i in range(M.nrows()):
        for j in range(M.ncols()):
            v = M[i, j]
            out[i, j] = Fraction(int(v.p), int(v.q))
    return out


def reachable_subspace(A: np.ndarray, B: np.ndarray) -> tuple[tuple[int, ...], np.ndarray] | None:
    r"""The states that span the reachable subspace of ``(A, B)`` and its basis, exactly.

    The subspace :math:`\mathcal R` spanned by :math:`B, AB, \dots, A^{n-1}B` (computed in exact
    rational arithmetic) is :math:`A`-invariant and holds every solution from
    :math:`\zeta(0) = 0`. The reduced row echelon form of the transposed Krylov matrix gives
    its basis :math:`V` (``n x r``) whose rows at the pivot states ``P`` are the identity:
    every :math:`\zeta \in \mathcal R` is :math:`V\zeta_P`, so the other states are fixed
    combinations of the pivot ones. None when :math:`\mathcal R` is the whole space.
    Measured on the paper study's adaptive loops: 5 of the 7 states of the design plant's
    loop and 9 of the 11 of the truth plant's span it, exactly (the filters of ``u_p`` and
    of ``y`` and the regressors :math:`\varphi` obey two linear identities along every
    solution).
    """
    n = A.shape[0]
    if n == 0 or B.size == 0:
        return None
    # the transposed Krylov matrix, built in flint: its rows are the columns of A^k B
    Aq, block = qmat(A), qmat(B)
    entries = []
    for k in range(n):
        if k:
            block = Aq * block
        entries.extend(block.transpose().entries())
    echelon, rank = fmpq_mat(n * B.shape[1], n, entries).rref()
    if rank == n:
        return None
    rows = _fractions(echelon)[:rank]
    pivots = tuple(int(next(j for j in range(n) if row[j] != 0)) for row in rows)
    return pivots, rows.T


def restrict(
    A: np.ndarray, B: np.ndarray, pivots: tuple[int, ...], V: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(A_r, B_r)`` with :math:`AV = VA_r` and :math:`B = VB_r`, checked exactly (in flint);
    None when an identity fails (then the caller keeps the full system)."""
    P = list(pivots)
    Vq, Br = qmat(V), B[P, :]
    Arq = qmat(A[P, :]) * Vq
    if not (qmat(A) * Vq == Vq * Arq and qmat(B) == Vq * qmat(Br)):
        return None
    return _fractions(Arq), Br
