r"""Dissipation certificates for the adaptation integrals, solved in floats, checked exactly.

The excursion :math:`\tilde\theta_i(t) = -\mathrm{sgn}(\rho^*)\Gamma_i\int_0^t y\varphi_i` keeps the
sign cancellations of :math:`y\varphi_i` when the integral is bounded as a quadratic form. For the
linear :math:`\zeta`-system of :mod:`workbench.worstcase.certify.adaptive.model` with inputs
:math:`u = (d, \psi, r)`, :math:`y\varphi_i = [\zeta; u]^T M_i [\zeta; u]`. On the nodes
:math:`t_j = jT/N` take symmetric :math:`P_j`, multipliers
:math:`\Lambda_j = \mathrm{diag}(\lambda_{j,d}, \lambda_{j,\psi}, \lambda_{j,r}) \ge 0` on each
segment and :math:`\nu_j \ge 0`, with :math:`P(t)` the continuous piecewise-affine interpolation of
the :math:`P_j` (a finite-horizon storage :math:`V = \zeta^T P(t)\zeta`). Require, on every segment
at both of its ends (:math:`\dot P_j = (P_{j+1} - P_j)N/T`),

.. math::

    L_j(t) = \begin{bmatrix} \dot P_j + A^T P(t) + P(t) A & P(t) B \\ B^T P(t) & -\Lambda_j
    \end{bmatrix} \pm M_i \preceq 0, \qquad P_j + \nu_j P_L \succeq 0 .

:math:`L_j(t)` is affine in :math:`t` on the segment, so it is :math:`\preceq 0` on all of it;
likewise :math:`P(t) + \nu(t) P_L \succeq 0` for the interpolated :math:`\nu`. Along any
solution :math:`\frac{d}{dt}V \pm y\varphi_i \le u^T\Lambda(t)u` for almost every t;
integrating from :math:`\zeta(0) = 0`,

.. math::

    \pm\int_0^t y\varphi_i \le \int_0^t u^T\Lambda u - \zeta(t)^T P(t)\zeta(t)
    \le \sum_k U_k^2 \int_0^t \lambda_k + \nu(t)\, X_P^2,

for every measurable input with :math:`|d| \le \bar d`, :math:`|\psi| \le \Psi`,
:math:`|r| \le \rho`; the right side is piecewise affine in t, so its largest value over
:math:`[0, T]` is at a node. :math:`X_P` bounds :math:`\|\zeta(t)\|_{P_L}`, from a Lyapunov weight
:math:`P_L \succ 0`, :math:`A^T P_L + P_L A + 2\alpha P_L \preceq 0`:
:math:`\|\zeta(t)\|_{P_L} \le \frac{1 - e^{-\alpha T}}{\alpha}\sum_k \|B_k\|_{P_L} U_k`.
The time-varying storage is what lets the bound see the finite horizon (the resonant build-up
of the loop takes several of its 8 s time constants). Every matrix inequality is decided in
exact rational arithmetic on the exact model (:func:`workbench.verify.exact.definiteness`); the
solver (:class:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver`) only
proposes the numbers.

*A constraint on* :math:`\psi` (the windowed certificate's, :mod:`~workbench.worstcase.certify.
adaptive.windowed.constraint`). Where it is known that on piece ``j`` every solution satisfies
:math:`[\zeta; u]^T G_j [\zeta; u] \ge 0` (there: :math:`\psi^2 \le \sum_i \kappa_{j,i}
\varphi_i^2`, so :math:`G_j = \sum_i \kappa_{j,i} r_i r_i^T - e_\psi e_\psi^T`), the
inequalities may carry :math:`+\mu_j G_j` with a multiplier :math:`\mu_j \ge 0`
(S-procedure): along such a solution :math:`\frac{d}{dt}V \pm y\varphi_i \le u^T\Lambda u -
\mu_j [\zeta; u]^T G_j [\zeta; u] \le u^T\Lambda u`, so the bound above holds unchanged, for
every solution that satisfies the constraint. The :math:`\psi^2` that the constraint absorbs
is no longer charged as :math:`\lambda_\psi\Psi^2`.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.linalg as sla
from flint import fmpq, fmpq_mat

from workbench.verify.exact import definiteness, qmat, qnum, sym
from workbench.worstcase.certify.adaptive.model import AdaptiveModel
from workbench.worstcase.certify.certificate import CHECK_FAILED, UNSTABLE, Failed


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
) -> dict[str, Any] | Failed:
    """Exact: :math:`P_L \\succ 0`, :math:`A^T P_L + P_L A + 2\\alpha P_L \\preceq 0` for each A.

    Returns ``{"mu": Fraction, "Lam": Fraction}`` with :math:`\\mu I \\preceq P_L \\preceq
    \\Lambda I` (both proven), or :class:`Failed` saying why the check failed.
    """
    if not alpha > 0:
        return Failed(
            UNSTABLE, "the frozen loop is not exponentially stable (no decay rate alpha > 0)"
        )
    P = sym(qmat(PL))
    a = qnum(float(alpha))
    for A in A_list:
        Aq = qmat(A)
        lyap = -(Aq.transpose() * P + P * Aq + P * (2 * a))
        if definiteness(lyap) == "indefinite":
            return Failed(
                CHECK_FAILED,
                "Lyapunov weight check failed: A'P_L + P_L A + 2 alpha P_L is not <= 0",
            )
    ev = np.linalg.eigvalsh(np.asarray(PL, float))
    mu, lam = Fraction(float(ev[0]) * 0.5), Fraction(float(ev[-1]) * 2.0)
    n = P.nrows()
    ident = fmpq_mat(n, n, [fmpq(int(i == j)) for i in range(n) for j in range(n)])
    if not mu > 0 or definiteness(P - ident * qnum(mu)) == "indefinite":
        return Failed(CHECK_FAILED, "Lyapunov weight P_L is not positive definite")
    if definiteness(ident * qnum(lam) - P) == "indefinite":
        return Failed(CHECK_FAILED, "Lyapunov weight P_L has no proven upper eigenvalue bound")
    return {"mu": mu, "Lam": lam}


def state_coefficients(B: np.ndarray, PL: np.ndarray, alpha: float, horizon: float) -> np.ndarray:
    """Float :math:`\\tau\\|B_k\\|_{P_L}`: :math:`X_P \\le \\sum_k` coefficient_k :math:`U_k`."""
    tau = (1.0 - np.exp(-alpha * horizon)) / alpha if alpha > 0 else horizon
    return np.array([tau * np.sqrt(max(0.0, float(b @ PL @ b))) for b in B.T])


SEGMENTS = 5

#: Largest relative float violation of the inequalities an answer may have: none. Every answer
#: is solved at a safety margin (:mod:`~workbench.worstcase.certify.adaptive.attempts`), so a
#: proven one shows no positive eigenvalue in floats either; one whose float check is
#: positive, however slightly, is what the exact check refuses. Measured on the two-mode plant
#: ``user_plant`` of ``tests/worstcase/certify/adaptive/conftest.py`` (mrac at dbar 1): the 12
#: answers that a screen at 1e-8 had let through with a positive violation (1.9e-10 to 5.4e-9)
#: all failed the exact check, and since the exact check decides only the chosen claim, each
#: of them cost a whole candidate (the certificate was null). The 1e-6 to 3e-5 of the
#: "inaccurate" answers CLARABEL gives on the truth plant's windowed storages are refused as
#: before.
VIOLATION = 0.0


def node_values(lam: Any, nu: Any, U2: Any, X2: Any, horizon: Any) -> list[Any]:
    r"""The bound :math:`\sum_k U_k^2\int_0^{t_j}\lambda_k + \nu_j X_P^2` at every node.

    Works on floats and on arb balls alike (*U2*, *X2*, *horizon* of the same kind).
    """
    N = len(lam)
    h = horizon / N
    out, cum = [], 0 * X2
    for j in range(N + 1):
        out.append(cum + nu[j] * X2)
        if j < N:
            cum = cum + h * sum((lam[j][k] * U2[k] for k in range(1, len(U2))), lam[j][0] * U2[0])
    return out


def check_rate(
    model: AdaptiveModel,
    phi: str,
    sign: int,
    P: np.ndarray,
    lam: np.ndarray,
    nu: np.ndarray,
    PL: np.ndarray,
    horizon: float,
    mu: np.ndarray | None = None,
    forms: Sequence[fmpq_mat] | None = None,
) -> bool:
    """Exact check of every matrix inequality of the module docstring on the exact model.

    The matrices are exact rationals in C (:func:`workbench.verify.exact.qmat`); every float
    of *P*, *lam*, *nu*, *PL* and *mu* is the rational it represents. With *mu*, the
    inequalities carry ``mu_j G_j`` for the exact forms *forms* of a constraint (the module
    docstring), which the caller derives from what the constraint assumes.
    """
    if (mu is None) != (forms is None):
        return False
    A, B = model.A, model.B
    n, m = A.shape[0], B.shape[1]
    P, lam, nu = np.asarray(P, float), np.asarray(lam, float), np.asarray(nu, float)
    N = lam.shape[0]
    if P.shape != (N + 1, n, n) or nu.shape != (N + 1,) or lam.shape != (N, m):
        return False
    if np.any(lam < 0) or np.any(nu < 0) or not np.all(np.isfinite(P)):
        return False
    if mu is not None:
        mu = np.asarray(mu, float)
        if mu.shape != (N,) or np.any(mu < 0) or forms is None or len(forms) != N:
            return False
        if any(G.nrows() != n + m or G.ncols() != n + m for G in forms):
            return False
    Aq, Bq = qmat(A), qmat(B)
    AqT = Aq.transpose()
    inv_h = qnum(N) / qnum(float(horizon))
    Pq = [sym(qmat(Pj)) for Pj in P]
    Mq = qmat(quadratic_form(model, phi, exact=True)) * sign
    PLq = sym(qmat(PL))
    for j in range(N):
        dP = (Pq[j + 1] - Pq[j]) * inv_h
        Mj = Mq if mu is None or forms is None else Mq + forms[j] * qnum(float(mu[j]))
        for Pe in (Pq[j], Pq[j + 1]):
            top = dP + AqT * Pe + Pe * Aq
            cross = Pe * Bq
            entries = []
            for r in range(n + m):
                for c in range(n + m):
                    if r < n and c < n:
                        v = top[r, c]
                    elif r < n:
                        v = cross[r, c - n]
                    elif c < n:
                        v = cross[c, r - n]
                    else:
                        v = -qnum(float(lam[j, r - n])) if r == c else fmpq(0)
                    entries.append(-(v + Mj[r, c]))
            if definiteness(fmpq_mat(n + m, n + m, entries)) == "indefinite":
                return False
    return all(definiteness(Pq[j] + PLq * qnum(float(nu[j]))) != "indefinite" for j in range(N + 1))
