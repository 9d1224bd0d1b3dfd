r"""Balanced coordinates for the storage LMIs of
:mod:`~workbench.worstcase.certify.adaptive.dissipation`: a float change of the state
coordinates in which CLARABEL solves what it cannot solve in the model's own.

In the coordinates :math:`\zeta = T\xi` the model is :math:`(T^{-1}AT, T^{-1}B, CT)`, and a
storage :math:`\xi^T P_\xi(t)\xi` is the storage :math:`\zeta^T T^{-T}P_\xi(t)T^{-1}\zeta`: every
matrix inequality of the LMI holds for :math:`P_\xi` in the new coordinates exactly when it holds
for :math:`T^{-T}P_\xi T^{-1}` in the old ones (a congruence with the invertible
:math:`\mathrm{diag}(T, I)`), with the same multipliers. :func:`balancing` takes the
:math:`T` of the balanced realisation (Moore's: both Gramians equal and diagonal), in which
no state direction is much weaker in reaching the outputs or in being reached by the inputs
than another.

Nothing here is part of the proof. The answer is mapped back to the model's coordinates in
floats (:func:`restore`), and there it is screened and checked exactly like any other answer
(:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate`, on the exact model): a
poor :math:`T` or the rounding of the map can only cost an answer, never pass a wrong one.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["COND_LIMIT", "balancing", "restore", "transform"]

#: A balancing transformation with a larger condition number is not used (the answers mapped
#: back would lose to rounding what the safety margin gives them).
COND_LIMIT = 1e8


def balancing(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray | None:
    r"""The :math:`T` of the balanced realisation of the stable ``(A, B, C)``, or None.

    With the Gramians :math:`W_c = L L^T` (:math:`A W_c + W_c A^T + BB^T = 0`) and
    :math:`W_o` (:math:`A^T W_o + W_o A + C^T C = 0`), and :math:`L^T W_o L = U\Sigma^2U^T`,
    :math:`T = LU\Sigma^{-1/2}` gives :math:`T^{-1}W_cT^{-T} = T^TW_oT = \Sigma`. None where a
    Gramian is not positive definite in floats (a state nearly unreached or unseen), ``A`` is
    not stable, or :math:`T` is worse conditioned than :data:`COND_LIMIT`.
    """
    A, B, C = (np.asarray(M, float) for M in (A, B, C))
    if A.size == 0 or not np.all(np.isfinite(A)) or np.max(np.linalg.eigvals(A).real) >= 0:
        return None
    try:
        Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
        L = np.linalg.cholesky(0.5 * (Wc + Wc.T))
        U, s, _ = np.linalg.svd(L.T @ (0.5 * (Wo + Wo.T)) @ L)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(s > 0):
        return None
    T = L @ U @ np.diag(s**-0.25)
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > COND_LIMIT:
        return None
    return T


def transform(
    T: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    PL: np.ndarray,
    M: np.ndarray,
    forms: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    r"""A storage LMI's data in the coordinates :math:`\zeta = T\xi`: :math:`T^{-1}AT`,
    :math:`T^{-1}B`, the Lyapunov weight :math:`T^TP_LT`, and the quadratic form *M* (and each
    constraint form of *forms*) on :math:`[\zeta; u]` congruent by :math:`\mathrm{diag}(T, I)`."""
    Ti = np.linalg.inv(T)
    E = sla.block_diag(T, np.eye(B.shape[1]))
    moved = None if forms is None else np.array([E.T @ G @ E for G in forms])
    return Ti @ A @ T, Ti @ B, T.T @ PL @ T, E.T @ M @ E, moved


def restore(T: np.ndarray, P: np.ndarray) -> np.ndarray:
    r"""Storages :math:`P_\xi` (shape ``(N + 1, n, n)``) of the balanced coordinates as
    :math:`T^{-T}P_\xi T^{-1}` in the model's, symmetrised."""
    Ti = np.linalg.inv(T)
    out = np.array([Ti.T @ Pj @ Ti for Pj in P])
    return 0.5 * (out + np.swapaxes(out, 1, 2))
