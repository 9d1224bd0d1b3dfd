r"""Dissipation certificates for the adaptation integrals, solved in floats, checked exactly.

The excursion :math:`\tilde\theta_i(t) = -\mathrm{sgn}(\rho^*)\Gamma_i\int_0^t y\varphi_i`
keeps the sign cancellations of :math:`y\varphi_i` when the integral is bounded as a quadratic
form. For the linear :math:`\zeta`-system of
:mod:`workbench.worstcase.certify_adaptive_model` with inputs :math:`u = (d, \psi, r)`,
:math:`y\varphi_i = [\zeta; u]^T M_i [\zeta; u]`, find :math:`P = P^T`,
:math:`\Lambda = \mathrm{diag}(\lambda_d, \lambda_\psi, \lambda_r) \ge 0`, :math:`\nu \ge 0` with

.. math::

    \begin{bmatrix} A^T P + P A & P B \\ B^T P & 0 \end{bmatrix} \pm M_i
    - \begin{bmatrix} 0 & 0 \\ 0 & \Lambda \end{bmatrix} \preceq 0, \qquad
    P + \nu P_L \succeq 0 .

Along any solution :math:`\frac{d}{dt}\zeta^T P\zeta \pm y\varphi_i \le u^T\Lambda u` (the
first matrix inequality applied to :math:`[\zeta; u]`); integrating from :math:`\zeta(0) = 0`,

.. math::

    \pm\int_0^t y\varphi_i \le \int_0^t u^T\Lambda u - \zeta(t)^T P\zeta(t)
    \le t\,(\lambda_d \bar d^2 + \lambda_\psi \Psi^2 + \lambda_r \rho^2) + \nu\, X_P^2,

for every measurable input with :math:`|d| \le \bar d`, :math:`|\psi| \le \Psi`,
:math:`|r| \le \rho`, where :math:`X_P` bounds :math:`\|\zeta(t)\|_{P_L}`. That bound comes
from a Lyapunov weight :math:`P_L \succ 0`, :math:`A^T P_L + P_L A + 2\alpha P_L \preceq 0`:
:math:`\|\zeta(t)\|_{P_L} \le \frac{1 - e^{-\alpha T}}{\alpha}\sum_k \|B_k\|_{P_L} U_k`.
Every matrix inequality is decided in exact rational arithmetic on the exact model
(:func:`workbench.verify.exact.definiteness`); the solver only proposes the numbers.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from workbench.verify.exact import definiteness
from workbench.worstcase.certify_adaptive_model import AdaptiveModel, qarray


def _rows(M: np.ndarray) -> list[list[Fraction]]:
    return [list(row) for row in M]


def _sym_q(M: np.ndarray) -> np.ndarray:
    return (M + M.T) * Fraction(1, 2)


def quadratic_form(model: AdaptiveModel, phi: str, *, exact: bool) -> np.ndarray:
    """:math:`M` with :math:`y\\varphi = [\\zeta; u]^T M [\\zeta; u]` (exact or float)."""
    outs = model.outputs if exact else model.outputs_f
    Cy, Dy = outs["y"]
    Cp, Dp = outs[phi]
    ry = np.concatenate([Cy, Dy])
    rp = np.concatenate([Cp, Dp])
    M = np.outer(ry, rp)
    return _sym_q(M) if exact else 0.5 * (M + M.T)


def lyapunov_weight(Af: np.ndarray) -> tuple[np.ndarray, float]:
    """A float :math:`P_L` and decay rate :math:`\\alpha` (half the slowest pole's)."""
    eig = np.linalg.eigvals(Af)
    alpha = 0.5 * float(-np.max(eig.real))
    alpha = float(Fraction(alpha).limit_denominator(1 << 20)) if alpha > 0 else 0.0
    n = Af.shape[0]
    P = sla.solve_continuous_lyapunov((Af + alpha * np.eye(n)).T, -np.eye(n))
    P = 0.5 * (P + P.T)
    return P / np.max(np.abs(np.linalg.eigvalsh(P))), alpha


def check_lyapunov(
    A_list: list[np.ndarray], PL: np.ndarray, alpha: float
) -> dict[str, Any] | str:
    """Exact: :math:`P_L \\succ 0`, :math:`A^T P_L + P_L A + 2\\alpha P_L \\preceq 0` for each A.

    Returns ``{"mu": Fraction, "Lam": Fraction}`` with :math:`\\mu I \\preceq P_L \\preceq
    \\Lambda I` (both proven), or the reason the check failed.
    """
    if not alpha > 0:
        return "the frozen loop is not exponentially stable (no decay rate alpha > 0)"
    P = _sym_q(qarray(PL))
    a = Fraction(float(alpha))
    for A in A_list:
        lyap = -(A.T @ P + P @ A + 2 * a * P)
        if definiteness(_rows(lyap)) == "indefinite":
            return "Lyapunov weight check failed: A'P_L + P_L A + 2 alpha P_L is not <= 0"
    ev = np.linalg.eigvalsh(np.asarray(PL, float))
    mu, lam = Fraction(float(ev[0]) * 0.5), Fraction(float(ev[-1]) * 2.0)
    n = P.shape[0]
    ident = np.empty((n, n), dtype=object)
    ident.fill(Fraction(0))
    for i in range(n):
        ident[i, i] = Fraction(1)
    if not mu > 0 or definiteness(_rows(P - mu * ident)) == "indefinite":
        return "Lyapunov weight P_L is not positive definite"
    if definiteness(_rows(lam * ident - P)) == "indefinite":
        return "Lyapunov weight P_L has no proven upper eigenvalue bound"
    return {"mu": mu, "Lam": lam}


def state_coefficients(B: np.ndarray, PL: np.ndarray, alpha: float, horizon: float) -> np.ndarray:
    """Float :math:`\\tau\\|B_k\\|_{P_L}`: :math:`X_P \\le \\sum_k` coefficient_k :math:`U_k`."""
    tau = (1.0 - np.exp(-alpha * horizon)) / alpha if alpha > 0 else horizon
    return np.array([tau * np.sqrt(max(0.0, float(b @ PL @ b))) for b in B.T])


def solve_rate(
    model: AdaptiveModel,
    phi: str,
    sign: int,
    U: np.ndarray,
    *,
    horizon: float,
    PL: np.ndarray,
    xcoef: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Minimise :math:`T\\sum_k\\lambda_k U_k^2 + \\nu X_P^2` over the LMI (floats).

    Returns ``(P, lam, nu)`` with a small safety margin, or None when the solver fails.
    """
    A, B = model.Af, model.Bf
    n, m = A.shape[0], B.shape[1]
    M = sign * quadratic_form(model, phi, exact=False)
    P = cp.Variable((n, n), symmetric=True)
    lam = cp.Variable(m, nonneg=True)
    nu = cp.Variable(nonneg=True)
    used = np.array([np.any(B[:, k] != 0) or np.any(M[n + k] != 0) for k in range(m)])
    zeros = np.zeros((m, m))
    top = cp.hstack([A.T @ P + P @ A, P @ B])
    bottom = cp.hstack([B.T @ P, zeros])
    lam_used = cp.multiply(lam, used.astype(float))
    L = cp.vstack([top, bottom]) + M - cp.bmat([[np.zeros((n, n)), np.zeros((n, m))],
                                               [np.zeros((m, n)), cp.diag(lam_used)]])
    scale = max(1e-30, float(np.max(np.abs(M))))
    X = float(xcoef @ U)
    weights = np.where(used, np.maximum(U, 1e-12 * max(1.0, float(np.max(U)))) ** 2, 0.0)
    for rel, solver in ((1e-9, "CLARABEL"), (1e-11, "CLARABEL"), (1e-9, "SCS"), (0.0, "CLARABEL")):
        margin = rel * scale
        cons = [
            0.5 * (L + L.T) << -margin * np.eye(n + m),
            P + nu * PL >> margin * np.eye(n),
        ]
        prob = cp.Problem(cp.Minimize(horizon * (weights @ lam) + X**2 * nu), cons)
        try:
            prob.solve(solver=solver)
        except cp.SolverError:
            continue
        if prob.status in ("optimal", "optimal_inaccurate") and P.value is not None:
            lam_v = np.where(used, np.maximum(lam.value, 0.0), 0.0) * (1 + 1e-7) + used * margin
            nu_v = float(max(nu.value, 0.0)) * (1 + 1e-7) + 1e-12
            return 0.5 * (P.value + P.value.T), lam_v, nu_v
    return None


def check_rate(
    model: AdaptiveModel,
    phi: str,
    sign: int,
    P: np.ndarray,
    lam: np.ndarray,
    nu: float,
    PL: np.ndarray,
) -> bool:
    """Exact check of both matrix inequalities of the module docstring on the exact model."""
    A, B = model.A, model.B
    n, m = A.shape[0], B.shape[1]
    if np.any(np.asarray(lam) < 0) or nu < 0:
        return False
    Pq = _sym_q(qarray(P))
    M = quadratic_form(model, phi, exact=True) * sign
    big = np.empty((n + m, n + m), dtype=object)
    big[:n, :n] = A.T @ Pq + Pq @ A
    big[:n, n:] = Pq @ B
    big[n:, :n] = (Pq @ B).T
    big[n:, n:] = np.empty((m, m), dtype=object)
    for i in range(m):
        for j in range(m):
            big[n + i, n + j] = Fraction(0)
        big[n + i, n + i] = -Fraction(float(lam[i]))
    big = big + M
    if definiteness(_rows(-big)) == "indefinite":
        return False
    return definiteness(_rows(Pq + Fraction(float(nu)) * _sym_q(qarray(PL)))) != "indefinite"
