"""The storage LMIs of :mod:`~workbench.worstcase.certify.adaptive.dissipation` as a cvxpy
problem, for the solvers that are not called directly (SCS, the last fallback of
:class:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver`): one canonicalisation per
shape and thread, the model's numbers set as parameters at each solve. Nothing here is part of
the proof: every answer is screened in floats and checked exactly.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.runtime.lru import kept
from workbench.worstcase.certify.adaptive import attempts

if TYPE_CHECKING:
    import cvxpy as cp

__all__ = ["PROGRAMS", "PROGRAMS_KEPT", "Program", "Weights", "program", "solve"]

#: Programs and conic data layouts kept per process (by shape; programs also by thread slot).
PROGRAMS_KEPT = 16


def solve(prob: cp.Problem, solver: str, **opts: Any) -> None:
    """:func:`workbench.verify.lmi.solve`, imported when a solve goes through cvxpy (SCS, the
    last fallback): CLARABEL's solves need neither it nor cvxpy, whose import takes about
    0.7 s."""
    from workbench.verify.lmi import solve as solve_lmi

    solve_lmi(prob, solver, **opts)


@dataclass(frozen=True)
class Weights:
    """What one LMI's solves share besides its quadratic form: ``h U^2`` and ``X^2``."""

    hweights: np.ndarray
    X2: float


class Program:
    """The cvxpy problem of :class:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver`
    for one shape ``(n, m, N)`` (see there), for the
    solvers that are not called directly (SCS, the last fallback): the model's matrices, the
    Lyapunov weight and the segment length are parameters too, so one canonicalisation serves
    every model of that shape; the solver's ``_attempt`` sets them at each solve."""

    def __init__(self, n: int, m: int, N: int):
        import cvxpy as cp

        self.P = [cp.Variable((n, n), symmetric=True) for _ in range(N + 1)]
        self.lam = cp.Variable((N, m), nonneg=True)
        self.nu = cp.Variable(N + 1, nonneg=True)
        beta = cp.Variable()
        self.A = cp.Parameter((n, n))
        self.B = cp.Parameter((n, m))
        self.PL = cp.Parameter((n, n), symmetric=True)
        self.inv_h = cp.Parameter(nonneg=True)  # N / horizon
        self.M = cp.Parameter((n + m, n + m), symmetric=True)
        self.hweights = cp.Parameter(m, nonneg=True)  # (horizon / N) * U_k^2
        self.X2 = cp.Parameter(nonneg=True)
        self.margin = cp.Parameter(nonneg=True)
        A, B = self.A, self.B
        cons = []
        cum: Any = 0
        for j in range(N):
            dP = self.inv_h * (self.P[j + 1] - self.P[j])
            for P in (self.P[j], self.P[j + 1]):
                L = cp.bmat([[dP + A.T @ P + P @ A, P @ B], [B.T @ P, -cp.diag(self.lam[j])]])
                L = L + self.M
                cons.append(0.5 * (L + L.T) << -self.margin * np.eye(n + m))
            cum = cum + self.lam[j] @ self.hweights
            cons.append(beta >= cum + self.X2 * self.nu[j + 1])
        cons.append(beta >= self.X2 * self.nu[0])
        for j in range(N + 1):
            cons.append(self.P[j] + self.nu[j] * self.PL >> self.margin * np.eye(n))
        self.problem = cp.Problem(cp.Minimize(beta), cons)
        assert self.problem.is_dpp()

    def solve(
        self, weights: Weights, M: np.ndarray, margin: float, solver: str, options: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(P, lam, nu)`` of one solve by *solver* with the model's numbers already set
        (:meth:`~workbench.worstcase.certify.adaptive.rate_solver.RateSolver._program`), or None
        when it fails."""
        import cvxpy as cp

        self.hweights.value, self.X2.value = weights.hweights, weights.X2
        self.M.value, self.margin.value = M, margin
        try:
            solve(self.problem, solver, **attempts.SOLVER_LIMITS[solver], **options)
        except cp.SolverError:
            return None
        Ps = [P.value for P in self.P if P.value is not None]
        lam, nu = self.lam.value, self.nu.value
        ok = self.problem.status in ("optimal", "optimal_inaccurate")
        if not (ok and len(Ps) == len(self.P) and lam is not None and nu is not None):
            return None
        return np.array(Ps), lam, nu


#: Compiled cvxpy programs by shape ``(n, m, N)`` and thread slot, most recently used last:
#: each is canonicalised once per process (0.2 to 0.4 s), and only where a solve reaches SCS.
PROGRAMS: OrderedDict[tuple[int, int, int, int], Program] = OrderedDict()


def program(n: int, m: int, N: int, slot: int = 0) -> Program:
    """The program of shape ``(n, m, N)`` for thread *slot* (one per thread that solves)."""
    return kept(PROGRAMS, (n, m, N, slot), lambda: Program(n, m, N), 2 * PROGRAMS_KEPT)
