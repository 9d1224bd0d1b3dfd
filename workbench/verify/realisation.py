r"""State-space helpers for the proofs: checked shapes, minimal realisations, scaling.

A SISO triple ``(A, B, C)`` here means :math:`\dot x = A x + B u`, :math:`y = C^T x`, with
``B`` and ``C`` columns, as in the paper (:math:`e_1 = C_c^T \bar e`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from workbench.errors import ParameterError


@dataclass(frozen=True, eq=False)
class Triple:
    """A checked SISO realisation: ``A`` (n x n), ``B`` and ``C`` (n x 1)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    def tf_at(self, s: complex) -> complex:
        """:math:`C^T (sI - A)^{-1} B` by a linear solve."""
        x = np.linalg.solve(s * np.eye(self.n) - self.A, self.B.ravel())
        return complex(self.C.ravel() @ x)


def triple(A: object, B: object, C: object, *, name: str = "system") -> Triple:
    """Validate shapes and finiteness; one-line ParameterError otherwise.

    Parameters
    ----------
    A, B, C : array_like
        ``A`` square n x n; ``B`` and ``C`` with n entries (any 1-column/1-row shape).
    name : str
        Used in error messages.
    """
    A_ = np.atleast_2d(np.asarray(A, float))
    B_ = np.asarray(B, float).reshape(-1, 1)
    C_ = np.asarray(C, float).reshape(-1, 1)
    n = A_.shape[0]
    if A_.ndim != 2 or A_.shape != (n, n) or n == 0:
        raise ParameterError(f"{name}.A must be a non-empty square matrix, got shape {A_.shape}")
    if B_.shape[0] != n or C_.shape[0] != n:
        raise ParameterError(
            f"{name} must have matching dimensions (A {n}x{n}, B and C with {n} entries), "
            f"got B with {B_.shape[0]} and C with {C_.shape[0]}"
        )
    if not (np.all(np.isfinite(A_)) and np.all(np.isfinite(B_)) and np.all(np.isfinite(C_))):
        raise ParameterError(f"{name} matrices must be finite, got NaN or inf")
    return Triple(A_, B_, C_)


def _range_basis(M: np.ndarray, rtol: float) -> np.ndarray:
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    if s.size == 0 or s[0] == 0:
        return U[:, :0]
    return U[:, : int(np.sum(s > rtol * s[0]))]


def _krylov(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    cols = [B / max(np.linalg.norm(B), 1e-300)]
    for _ in range(A.shape[0] - 1):
        v = A @ cols[-1]
        cols.append(v / max(np.linalg.norm(v), 1e-300))
    return np.hstack(cols)


def minimal(sys: Triple, *, rtol: float = 1e-8) -> tuple[Triple, dict[str, int]]:
    """Minimal realisation by orthogonal projection on the controllable, then observable part.

    Works in the coordinates of a diagonal balancing similarity of ``A`` (same transfer
    function), so the rank decisions do not depend on the units of the states.

    Returns the reduced triple and ``{"n", "controllable", "minimal"}`` dimensions. The
    controllable subspace is the range of the (column-normalised) Krylov matrix; within it the
    observable part is the row space of the observability matrix. Both are A-invariant (or
    have an A-invariant complement), so the projected triple has the same transfer function.
    """
    _, T = sla.matrix_balance(sys.A, permute=False, separate=False)
    Ti = np.linalg.inv(T)  # diagonal similarity first: rank decisions on balanced data
    A0, B0, C0 = Ti @ sys.A @ T, Ti @ sys.B, T.T @ sys.C
    B0n, C0n = B0 / max(np.linalg.norm(B0), 1e-300), C0 / max(np.linalg.norm(C0), 1e-300)
    Tc = _range_basis(_krylov(A0, B0n), rtol)
    A1, B1, C1 = Tc.T @ A0 @ Tc, Tc.T @ B0, Tc.T @ C0
    if A1.shape[0] == 0:
        return Triple(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 1))), {
            "n": sys.n,
            "controllable": 0,
            "minimal": 0,
        }
    V = _range_basis(_krylov(A1.T, Tc.T @ C0n), rtol)  # observable directions (columns)
    A2, B2, C2 = V.T @ A1 @ V, V.T @ B1, V.T @ C1
    return Triple(A2, B2, C2), {"n": sys.n, "controllable": A1.shape[0], "minimal": A2.shape[0]}


def balanced(sys: Triple) -> tuple[Triple, np.ndarray]:
    r"""Diagonal similarity that balances ``A`` (scipy ``matrix_balance``), plus unit scaling.

    Returns ``(scaled, M)`` with :math:`A' = T^{-1} A T / \|T^{-1} A T\|`,
    :math:`B' = k T^{-1} B`, :math:`C' = T^T C / k` (``k`` equalises the norms of ``B'`` and
    ``C'``). A ``P'`` solving the KYP conditions for the scaled triple gives
    :math:`P = M^T P' M` with :math:`M = k\, T^{-1}` for the original; the time scaling of
    ``A`` changes only the size of the margin, not its sign.
    """
    _, T = sla.matrix_balance(sys.A, permute=False, separate=False)
    T = np.asarray(T, float)
    Ti = np.linalg.inv(T)
    A = Ti @ sys.A @ T
    scale = max(float(np.linalg.norm(A, 2)), 1e-300)
    B = Ti @ sys.B
    C = T.T @ sys.C
    nb, nc = max(float(np.linalg.norm(B)), 1e-300), max(float(np.linalg.norm(C)), 1e-300)
    k = float(np.sqrt(nc / nb))
    return Triple(A / scale, B * k, C / k), k * Ti


def project_equality(P: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    r"""Smallest symmetric correction making :math:`P B = C` hold to rounding.

    :math:`\Delta = (r b^T + b r^T)/b^Tb - (b^T r)\, b b^T/(b^Tb)^2` with :math:`r = C - P B`.
    """
    P = 0.5 * (P + P.T)
    b, r = B.reshape(-1, 1), (C.reshape(-1, 1) - P @ B.reshape(-1, 1))
    bb = float((b.T @ b)[0, 0])
    if bb == 0:
        return P
    delta = (r @ b.T + b @ r.T) / bb - float((b.T @ r)[0, 0]) * (b @ b.T) / bb**2
    return P + delta
