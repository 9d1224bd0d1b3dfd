r"""KYP conditions as cvxpy margin problems, solved twice and re-checked without the solver.

Strict variant (the KYP/Meyer lemma behind eq 26 with :math:`Q > 0`)::

    maximise t  s.t.  t I <= P <= kappa I,  P A + A^T P <= -t I,  P B = C,  t <= 1

Non-strict variant (:math:`Q \ge 0`): the same with :math:`P A + A^T P \le 0`. Both are posed on
a balanced, unit-scaled copy of the triple (:func:`~workbench.verify.realisation.balanced`), so
the margin ``t`` is dimensionless; ``kappa`` only bounds :math:`P` to keep the problem bounded.

Verdicts: ``holds`` only if the solver's :math:`P`, corrected to satisfy :math:`P B = C` to
rounding, passes numpy eigenvalue checks against ``tol`` in the scaled coordinates (a congruence
of the original ones, so definiteness is the same; the original-coordinate numbers are reported
too); ``fails`` only with a certificate: a dual point re-checked here (stationarity repaired
into a PSD multiplier, weak duality giving :math:`t^* \le` bound :math:`< -` ``tol``), or an
exact frequency-domain argument supplied by the caller (the strict LMI implies SPR, the
non-strict one PR, for any realisation); otherwise ``inconclusive``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from workbench.verify.exact import exact_check
from workbench.verify.realisation import Triple, balanced, minimal, project_equality

SOLVERS = ("CLARABEL", "SCS")
TOL = 1e-7
KAPPA = 1e3
PSD_TOL = 1e-8  # relative PSD tolerance of re-checked dual multipliers
EXACT_MAX_N = 8  # exact rational re-check of a returned P up to this size


def solve(prob: cp.Problem, solver: str, **opts: Any) -> None:
    """``prob.solve(solver=solver, **opts)``, with CLARABEL kept on one thread.

    CLARABEL's thread pool does not survive ``fork``: once a process has solved a large enough
    SDP with it, a forked worker (the report's steps, sweeps, design candidates) that solves
    another one waits forever. One thread avoids the pool; these LMIs are small.
    """
    if solver == "CLARABEL":
        opts = {"max_threads": 1, **opts}
    prob.solve(solver=solver, **opts)


@dataclass(frozen=True, eq=False)
class SolverRun:
    """One solve: status, margin, statistics, the re-checked P and the dual bound."""

    solver: str
    status: str
    margin: float | None
    solve_s: float
    iterations: int | None
    P: np.ndarray | None
    recheck: dict[str, Any]
    dual_bound: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "solver": self.solver,
            "status": self.status,
            "margin": self.margin,
            "solve_s": self.solve_s,
            "iterations": self.iterations,
            "recheck": self.recheck,
            "dual_bound": self.dual_bound,
        }


@dataclass(frozen=True, eq=False)
class KypResult:
    """Verdict of one KYP variant on one triple, from all solvers."""

    variant: str
    verdict: str
    margin: float | None
    reason: str
    runs: tuple[SolverRun, ...]
    dims: dict[str, int]
    disagreement: float | None
    P: np.ndarray | None = field(default=None)
    exact: dict[str, Any] | None = field(default=None)

    def to_dict(self) -> dict[str, Any]:
        return {
            "variant": self.variant,
            "verdict": self.verdict,
            "margin": self.margin,
            "reason": self.reason,
            "dims": self.dims,
            "solver_disagreement": self.disagreement,
            "exact_rational_check": self.exact,
            "runs": [r.to_dict() for r in self.runs],
            "P": None if self.P is None else self.P.tolist(),
        }


def recheck(sys: Triple, P: np.ndarray, *, strict: bool, tol: float = TOL) -> dict[str, Any]:
    """Numpy check of P > 0, P A + A^T P (< or <=) 0 and P B = C, relative to the data's size."""
    P = 0.5 * (P + P.T)
    normP = max(float(np.linalg.norm(P, 2)), 1e-300)
    L = P @ sys.A + sys.A.T @ P
    scaleL = normP * max(float(np.linalg.norm(sys.A, 2)), 1e-300)
    p_min = float(np.min(np.linalg.eigvalsh(P))) / normP
    l_max = float(np.max(np.linalg.eigvalsh(0.5 * (L + L.T)))) / scaleL
    resid = float(np.linalg.norm(P @ sys.B - sys.C)) / max(float(np.linalg.norm(sys.C)), 1e-300)
    ok_eq = resid <= tol
    ok = p_min > tol and ok_eq and (l_max < -tol if strict else l_max <= tol)
    margin = min(p_min, -l_max) if strict else p_min
    return {
        "lambda_min_P_rel": p_min,
        "lambda_max_PA_ATP_rel": l_max,
        "equality_residual_rel": resid,
        "tol": tol,
        "passes": bool(ok),
        "margin": margin,
    }


def _psd(Z: Any) -> np.ndarray:
    Z = 0.5 * (np.asarray(Z, float) + np.asarray(Z, float).T)
    w, V = np.linalg.eigh(Z)
    return np.asarray((V * np.clip(w, 0, None)) @ V.T)


def _stationary_y(A: np.ndarray, B: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares y for S + (y B^T + B y^T)/2 = 0, and the residual R it leaves."""
    n = A.shape[0]
    rows = []
    for k in range(n):
        e = np.zeros((n, 1))
        e[k] = 1.0
        rows.append((0.5 * (e @ B.T + B @ e.T)).ravel())
    y = np.linalg.lstsq(np.array(rows).T, -S.ravel(), rcond=None)[0].reshape(-1, 1)
    R = S + 0.5 * (y @ B.T + B @ y.T)
    return y, 0.5 * (R + R.T)


def _dual_bound(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, cons: list[Any], *, strict: bool
) -> float | None:
    """Weak-duality upper bound on t*, valid without the bound P <= kappa I, re-checked.

    For multipliers Z1, Z3 >= 0, y, mu >= 0 with Z1 - (A Z3 + Z3 A^T) + (y B^T + B y^T)/2 = 0
    and tr Z1 + tr Z3 + mu = 1 (strict; tr Z1 + mu = 1 non-strict), every feasible (P, t) of
    the unbounded problem has t <= mu - y^T C. The solver's Z1, Z3 are projected on the PSD
    cone, y is refitted by least squares and the residual moved into Z1 (Z1' = Z1 - R), which
    must stay PSD up to ``PSD_TOL`` of its size (interior-point multipliers sit on the cone's
    boundary, so exact PSD-ness cannot be asked for); otherwise there is no certificate.
    """
    duals = [c.dual_value for c in cons]
    if duals[0] is None or duals[2] is None:
        return None
    Z1, Z3 = _psd(duals[0]), _psd(duals[2])
    y, R = _stationary_y(A, B, Z1 - (A @ Z3 + Z3 @ A.T))
    Z1 = Z1 - R
    size = max(float(np.linalg.norm(Z1)) + float(np.linalg.norm(Z3)), 1e-300)
    if float(np.min(np.linalg.eigvalsh(Z1))) < -PSD_TOL * size:
        return None
    total = float(np.trace(Z1)) + (float(np.trace(Z3)) if strict else 0.0)
    if total <= 1e-12 * size:
        return None
    mu = 1.0 - total
    if mu < 0:  # scale every multiplier so the t-coefficient vanishes with mu = 0
        y, mu = y / total, 0.0
    return float(mu - float((y.T @ C)[0, 0]))


def _farkas(A: np.ndarray, B: np.ndarray, C: np.ndarray, solver: str) -> float | None:
    """Infeasibility certificate of {P A + A^T P <= 0, P B = C} (any P), solved and re-checked.

    The alternative system: Z3 >= 0 and y with (y B^T + B y^T)/2 = A Z3 + Z3 A^T and
    y^T C = 1. For any P of the set, 0 <= <Z3, -(PA + A^T P)> = -y^T P B = -y^T C = -1: a
    contradiction. Solved as a small SDP, then re-checked in numpy (PSD to 1e-10, stationarity
    residual to 1e-9 of the multipliers' size). Returns -y^T C / ||Z3|| (negative: certified).
    """
    n = A.shape[0]
    Z3, y = cp.Variable((n, n), symmetric=True), cp.Variable((n, 1))
    cons = [Z3 >> 0, 0.5 * (y @ B.T + B @ y.T) == A @ Z3 + Z3 @ A.T, y.T @ C == 1]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solve(cp.Problem(cp.Minimize(cp.trace(Z3)), cons), solver)
    except cp.error.SolverError:
        return None
    if Z3.value is None or y.value is None:
        return None
    Zv, yv = _psd(Z3.value), np.asarray(y.value)
    size = max(float(np.linalg.norm(Zv)), 1e-300)
    R = 0.5 * (yv @ B.T + B @ yv.T) - (A @ Zv + Zv @ A.T)
    if float(np.linalg.norm(R)) > 1e-9 * max(size, float(np.linalg.norm(yv))):
        return None
    value = float((yv.T @ C)[0, 0])
    return -value / size if value > 0 else None


def _solve(sys: Triple, *, strict: bool, solver: str, kappa: float, tol: float) -> SolverRun:
    scaled, M = balanced(sys)
    A, B, C = scaled.A, scaled.B, scaled.C
    n = sys.n
    P = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    eye = np.eye(n)
    lyap = P @ A + A.T @ P
    cons = [
        P - t * eye >> 0,
        kappa * eye - P >> 0,
        (-lyap - t * eye >> 0) if strict else (-lyap >> 0),
        P @ B == C,
        t <= 1,
    ]
    prob = cp.Problem(cp.Maximize(t), cons)
    opts: dict[str, Any] = {}
    if solver == "SCS":
        opts = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 5_000}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # inaccuracy shows in the status and the re-check
            solve(prob, solver, **opts)
        status = str(prob.status)
    except cp.error.SolverError as exc:
        status = f"solver_error: {exc}"
    elapsed = time.perf_counter() - t0
    stats = prob.solver_stats if status in ("optimal", "optimal_inaccurate") else None
    iters = None if stats is None or stats.num_iters is None else int(stats.num_iters)
    if P.value is None or t.value is None:
        farkas = _farkas(A, B, C, solver) if status == "infeasible" and not strict else None
        return SolverRun(solver, status, None, elapsed, iters, None, {"passes": False}, farkas)
    P_scaled = project_equality(P.value, B, C)
    check = recheck(scaled, P_scaled, strict=strict, tol=tol)
    P_orig = project_equality(M.T @ P_scaled @ M, sys.B, sys.C)
    check["original_coordinates"] = recheck(sys, P_orig, strict=strict, tol=tol)
    bound = _dual_bound(A, B, C, cons, strict=strict)
    return SolverRun(solver, status, float(t.value), elapsed, iters, P_orig, check, bound)


def kyp_lmi(
    sys: Triple,
    *,
    strict: bool,
    solvers: tuple[str, ...] = SOLVERS,
    tol: float = TOL,
    kappa: float = KAPPA,
    not_certified_by_fd: str | None = None,
) -> KypResult:
    """Decide the KYP condition on ``sys`` (full realisation) with every solver.

    Parameters
    ----------
    sys : Triple
        ``(A, B, C)``; may be non-minimal (its minimal dimension is reported in ``dims``).
    strict : bool
        ``True``: :math:`P A + A^T P < 0`; ``False``: :math:`\\le 0`.
    solvers : tuple of str
        cvxpy solver names.
    tol : float
        Relative tolerance of the re-check (eigenvalues, equality residual) and the dual bound.
    kappa : float
        Upper bound on the scaled P.
    not_certified_by_fd : str or None
        An exact frequency-domain reason why the condition cannot hold (e.g. "not SPR: ..."),
        used as the certificate for ``fails`` when no dual certificate is found.

    Returns
    -------
    KypResult
    """
    _, dims = minimal(sys)
    runs = tuple(_solve(sys, strict=strict, solver=s, kappa=kappa, tol=tol) for s in solvers)
    margins = [r.margin for r in runs if r.margin is not None]
    disagreement = float(max(margins) - min(margins)) if len(margins) > 1 else None
    passing = [r for r in runs if r.recheck.get("passes")]
    certified = [r for r in runs if r.dual_bound is not None and r.dual_bound < -tol]
    variant = "strict" if strict else "non-strict"
    if passing and not_certified_by_fd is None:
        best = max(passing, key=lambda r: float(r.recheck["margin"]))
        exact = None
        if best.P is not None and sys.n <= EXACT_MAX_N:
            exact = exact_check(sys.A, sys.B, sys.C, best.P)
            exact["certified"] = exact["P"] == "pd" and (
                exact["Q"] == "pd" if strict else exact["Q"] in ("pd", "psd")
            )
        return KypResult(
            variant,
            "holds",
            float(best.recheck["margin"]),
            f"P from {best.solver} re-checked in numpy (tol {tol:g})"
            + ("; exactly over the rationals too" if exact and exact["certified"] else ""),
            runs,
            dims,
            disagreement,
            best.P,
            exact,
        )
    if passing and not_certified_by_fd is not None:
        return KypResult(
            variant,
            "inconclusive",
            None,
            "a re-checked P contradicts the exact frequency-domain test: " + not_certified_by_fd,
            runs,
            dims,
            disagreement,
        )
    if certified:
        best = min(certified, key=lambda r: float(r.dual_bound or 0.0))
        return KypResult(
            variant,
            "fails",
            best.dual_bound,
            (
                f"Farkas certificate from {best.solver} (re-checked): "
                f"-y^T C / ||Z3|| = {best.dual_bound:.3g} < 0"
                if best.status == "infeasible"
                else f"dual certificate from {best.solver}: t* <= {best.dual_bound:.3g} < 0 "
                "(re-checked)"
            ),
            runs,
            dims,
            disagreement,
        )
    if not_certified_by_fd is not None:
        bounds = [r.dual_bound for r in runs if r.dual_bound is not None]
        return KypResult(
            variant,
            "fails",
            min(margins) if margins else (min(bounds) if bounds else None),
            "exact frequency-domain certificate: " + not_certified_by_fd,
            runs,
            dims,
            disagreement,
        )
    return KypResult(
        variant,
        "inconclusive",
        max(margins) if margins else None,
        "no re-checked P and no certificate of infeasibility",
        runs,
        dims,
        disagreement,
    )
