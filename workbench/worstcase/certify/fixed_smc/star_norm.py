r"""Invariant-ellipsoid (star-norm) peak bound of ``fixed_smc`` with the S-procedure.

Boyd, El Ghaoui, Feron, Balakrishnan, *LMIs in System and Control Theory* (1994), ch. 6-8, and
Abedor, Nagpal, Poolla (1996). With :math:`\dot x = A x + b_d d + b_v v`, :math:`y = c_y x`,
:math:`s = c_s x` and :math:`v = -\eta \tanh(a s)`, the compensator lies in the sector
:math:`v (v + k s) \le 0`, :math:`k = \eta a`. If :math:`P \succ 0`, :math:`\alpha > 0`,
:math:`\tau \ge 0` satisfy

.. math::

    M = \begin{bmatrix} A^T P + P A + \alpha P & P b_d & P b_v - \tfrac{\tau k}{2} c_s^T \\
        b_d^T P & -\alpha / \bar d^2 & 0 \\
        b_v^T P - \tfrac{\tau k}{2} c_s & 0 & -\tau \end{bmatrix} \preceq 0,

then :math:`V = x^T P x` obeys :math:`\dot V \le -\alpha (V - d^2/\bar d^2) - \tau \sigma`,
:math:`\sigma = -v(v + ks) \ge 0`, so from rest :math:`V(t) \le 1` for all :math:`t` (the bound
holds on any horizon), and :math:`|y| \le \gamma` whenever
:math:`\begin{bmatrix} P & c_y^T \\ c_y & \gamma^2 \end{bmatrix} \succeq 0`.

cvxpy (Clarabel) finds :math:`P, \tau` for a scan of :math:`\alpha`; the certificate counts
only after :func:`recheck_lmi` decides :math:`P \succ 0`, :math:`-M \succeq 0` and the Schur
complement exactly over the rationals (every float taken as the rational it is), on the
exactly balanced and reduced data (power-of-two scaling, so the check is about the loop itself).
"""

from __future__ import annotations

import warnings
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, fmpq

from workbench.verify.exact import definiteness
from workbench.verify.lmi import solve
from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    NOT_APPLICABLE,
    PASSED,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.certify.fixed_smc.small_gain import SMC_ASSUMPTIONS, compensator_matches
from workbench.worstcase.certify.linear import loop_model, model_arrays, same_model
from workbench.worstcase.linear.affine import AffineModel
from workbench.worstcase.validated.l1 import balance, float_up, reduce_structurally

METHOD = "star-norm-lmi"


def lmi_data(model: AffineModel) -> tuple[np.ndarray, ...] | Failed:
    """``(A, b_d, b_v, c_y, c_s)`` reduced and exactly balanced, or why not."""
    iy, is_ = model.outputs.index("y"), model.outputs.index("s")
    jd, jv = model.inputs.index("d"), model.inputs.index("v")
    if np.any(model.D != 0):
        return Failed(NOT_APPLICABLE, "the star-norm LMI here needs no direct feed-through (D = 0)")
    B = model.B[:, [jd, jv]]
    C = model.C[[iy, is_], :]
    A, B, C = balance(*reduce_structurally(model.A, B, C))
    return A, B[:, [0]], B[:, [1]], C[[0], :], C[[1], :]


def _matrix(
    data: tuple[np.ndarray, ...], P: Any, alpha: Any, tau: Any, k: Any, dbar: Any
) -> list[list[Any]]:
    """The LMI matrix ``M`` (entries of whatever number type ``P, alpha, ...`` have)."""
    A, bd, bv, _, cs = data
    n = A.shape[0]
    Af = [[A[i, j] for j in range(n)] for i in range(n)]

    def pv(vec: np.ndarray) -> list[Any]:
        return [sum((P[i][j] * vec[j, 0] for j in range(n)), 0 * alpha) for i in range(n)]

    PA = [
        [sum((P[i][m] * Af[m][j] for m in range(n)), 0 * alpha) for j in range(n)] for i in range(n)
    ]
    top = [[PA[i][j] + PA[j][i] + alpha * P[i][j] for j in range(n)] for i in range(n)]
    pbd, pbv = pv(bd), pv(bv)
    cross = [pbv[i] - tau * k / 2 * cs[0, i] for i in range(n)]
    size = n + 2
    M = [[0 * alpha for _ in range(size)] for _ in range(size)]
    for i in range(n):
        for j in range(n):
            M[i][j] = top[i][j]
        M[i][n] = M[n][i] = pbd[i]
        M[i][n + 1] = M[n + 1][i] = cross[i]
    M[n][n] = -alpha / (dbar * dbar)
    M[n + 1][n + 1] = -tau
    return M


def _solve(data: tuple[np.ndarray, ...], alpha: float, k: float, dbar: float) -> dict | None:
    """Minimise gamma^2 for one alpha; None when the solver gives no point."""
    import cvxpy as cp

    A, bd, bv, cy, cs = data
    n = A.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    tau = cp.Variable(nonneg=True)
    g2 = cp.Variable()
    M = cp.bmat(
        [
            [A.T @ P + P @ A + alpha * P, P @ bd, P @ bv - tau * k / 2 * cs.T],
            [bd.T @ P, np.array([[-alpha / dbar**2]]), np.zeros((1, 1))],
            [bv.T @ P - tau * k / 2 * cs, np.zeros((1, 1)), -cp.reshape(tau, (1, 1), order="C")],
        ]
    )
    margin = 1e-9
    cons = [
        P >> margin * np.eye(n),
        (M + M.T) / 2 << -margin * np.eye(n + 2),
        cp.bmat([[P, cy.T], [cy, cp.reshape(g2, (1, 1), order="C")]]) >> 0,
    ]
    prob = cp.Problem(cp.Minimize(g2), cons)
    try:
        with warnings.catch_warnings():  # an inaccurate point is re-checked exactly anyway
            warnings.simplefilter("ignore")
            solve(prob, "CLARABEL")
    except cp.error.SolverError:
        return None
    if prob.status not in ("optimal", "optimal_inaccurate") or P.value is None:
        return None
    return {
        "P": 0.5 * (P.value + P.value.T),
        "tau": float(np.asarray(tau.value, float)),
        "gamma2": float(np.asarray(g2.value, float)),
    }


def certify_lmi(problem: Any) -> BoundCertificate:
    """The star-norm bound (see the module docstring), scanning ``alpha``."""
    model = loop_model(problem.loop, inputs=("d", "v"), outputs=("y", "s"))
    if isinstance(model, Failed):
        return BoundCertificate.none(METHOD, model.reason)
    data = lmi_data(model)
    if isinstance(data, Failed):
        return BoundCertificate.none(METHOD, data.reason)
    smc = problem.loop.setup["controller"]["smc"]
    k = float(smc["eta"]) * float(smc["a"])
    eig = np.linalg.eigvals(data[0])
    if eig.size and np.max(eig.real) >= 0:
        return BoundCertificate.none(METHOD, "the loop without compensator is not stable")
    decay = float(-np.max(eig.real)) if eig.size else 1.0
    best: dict | None = None
    for alpha in 2 * decay * np.geomspace(1e-3, 0.99, 9):
        sol = _solve(data, float(alpha), k, problem.dbar)
        if sol is not None and (best is None or sol["gamma2"] < best["gamma2"]):
            best = {**sol, "alpha": float(alpha)}
    if best is None:
        return BoundCertificate.none(METHOD, "the LMI solver found no feasible point")
    for inflate in (1e-7, 1e-5, 1e-3, 1e-1):
        gamma2 = best["gamma2"] * (1 + inflate) + 1e-300
        bound = float_up(arb(gamma2).sqrt())
        cert = BoundCertificate(
            bound=bound,
            certified=False,
            method=METHOD,
            assumptions=(*SMC_ASSUMPTIONS, "sector 0 <= eta tanh(a s) / s <= eta a"),
            candidates={METHOD: bound},
            arrays={**model_arrays(model), "P": best["P"]},
            details={
                "alpha": best["alpha"],
                "tau": best["tau"],
                "gamma2": gamma2,
                "k": k,
                "dbar": problem.dbar,
            },
        )
        check = recheck_lmi(cert, problem)
        why = check.reason
        if check.ok:
            from dataclasses import replace

            return replace(cert, certified=True)
    return BoundCertificate.none(METHOD, f"exact re-check failed: {why}", candidates={METHOD: None})


def _q(x: float) -> Fraction:
    return Fraction(float(x))


def recheck_lmi(cert: BoundCertificate, problem: Any) -> Recheck:
    """Exact rational re-check of a star-norm certificate (``P > 0``, ``M <= 0``, Schur)."""
    model = loop_model(problem.loop, inputs=("d", "v"), outputs=("y", "s"))
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if not same_model(cert, model):
        return Recheck.failed(CHECK_FAILED, "the stored state-space data are not the loop's")
    mismatch = compensator_matches(problem)
    if mismatch is not None:
        return Recheck.failed(mismatch.status, mismatch.reason)
    data = lmi_data(model)
    if isinstance(data, Failed):
        return Recheck.failed(data.status, data.reason)
    det = cert.details
    smc = problem.loop.setup["controller"]["smc"]
    if det.get("k") != float(smc["eta"]) * float(smc["a"]) or det.get("dbar") != problem.dbar:
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another eta a or dbar")
    P_float = np.asarray(cert.arrays.get("P"), float)
    n = data[0].shape[0]
    if P_float.shape != (n, n) or cert.bound is None:
        return Recheck.failed(NOT_APPLICABLE, "the certificate has no P of the loop's size")
    P = [[(_q(P_float[i, j]) + _q(P_float[j, i])) / 2 for j in range(n)] for i in range(n)]
    alpha, tau = _q(det["alpha"]), _q(det["tau"])
    if alpha <= 0 or tau < 0:
        return Recheck.failed(NOT_APPLICABLE, "alpha must be > 0 and tau >= 0")
    exact = tuple(np.vectorize(_q, otypes=[object])(m) for m in data)
    M = _matrix(exact, P, alpha, tau, _q(det["k"]), _q(problem.dbar))
    if definiteness(P) != "pd":
        return Recheck.failed(CHECK_FAILED, "P is not positive definite")
    if definiteness([[-v for v in row] for row in M]) == "indefinite":
        return Recheck.failed(CHECK_FAILED, "the dissipation matrix M is not negative semidefinite")
    cy = exact[3]
    g2 = _q(det["gamma2"])
    schur = [[*P[i], cy[0, i]] for i in range(n)] + [[*[cy[0, j] for j in range(n)], g2]]
    if definiteness(schur) == "indefinite":
        return Recheck.failed(CHECK_FAILED, "gamma^2 is below c P^-1 c^T")
    if not arb(cert.bound) * arb(cert.bound) >= arb(fmpq(g2.numerator, g2.denominator)):
        return Recheck.failed(CHECK_FAILED, "the bound is below sqrt(gamma^2)")
    return Recheck(ok=True, status=PASSED)
