"""CLARABEL's conic data of the storage LMIs, assembled directly: every cone's slack is the
matrix of the module docstring (checked entry by entry against numpy for random variables, with
and without the multipliers of a constraint on psi), and
the optimum is the one the cvxpy formulation of the same LMI reaches (a second method)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from workbench.verify.lmi import solve
from workbench.worstcase.certify.adaptive import attempts
from workbench.worstcase.certify.adaptive import dissipation as ds
from workbench.worstcase.certify.adaptive import rate_solver as rsolve
from workbench.worstcase.certify.adaptive import storage_program as sp
from workbench.worstcase.certify.adaptive.storage_data import StorageShape, svec

HORIZON = 2.5


def _unsvec(v: np.ndarray, q: int) -> np.ndarray:
    """The symmetric matrix of CLARABEL's vector *v* (upper triangle by columns, sqrt 2)."""
    S = np.zeros((q, q))
    k = 0
    for c in range(q):
        for r in range(c + 1):
            S[r, c] = S[c, r] = v[k] if r == c else v[k] / np.sqrt(2.0)
            k += 1
    return S


def test_svec_is_clarabels_triangle() -> None:
    """The inner product of two svec vectors is the trace inner product of the matrices."""
    rng = np.random.default_rng(1)
    X, Y = rng.normal(size=(2, 4, 4))
    X, Y = X + X.T, Y + Y.T
    assert svec(X) @ svec(Y) == pytest.approx(np.trace(X @ Y), rel=1e-13)
    assert np.allclose(_unsvec(svec(X), 4), X, rtol=0, atol=1e-15)


def test_every_slack_is_the_matrix_it_stands_for() -> None:
    """For random data and random variables, ``b - A x`` is, cone by cone: ``lam``, ``nu``,
    ``beta`` minus each node value, ``-margin I - M - L_j(P_e)`` for both ends of every piece,
    and ``P_j + nu_j P_L - margin I``; the objective is ``beta``."""
    n, m, N = 3, 2, 3
    rng = np.random.default_rng(7)
    shape = StorageShape(n, m, N)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    PL = rng.normal(size=(n, n))
    PL = PL @ PL.T
    M = rng.normal(size=(n + m, n + m))
    M = M + M.T
    inv_h, hw, X2, margin = 1.7, rng.uniform(0.1, 2.0, size=m), 0.3, 1e-3
    matrix, b, objective = shape.data(A, B, PL, inv_h, M, hw, X2, margin)
    x = rng.normal(size=shape.variables)
    s = b - matrix @ x
    t = n * (n + 1) // 2
    P = [_unsvec_P(x[j * t : (j + 1) * t], n) for j in range(N + 1)]
    lam = x[shape.first_lam : shape.first_nu].reshape(N, m)
    nu = x[shape.first_nu : shape.beta]
    beta = x[shape.beta]
    assert objective @ x == beta
    orthant = s[: shape.nonneg]
    cum = np.cumsum(lam @ hw)
    expect = np.concatenate([lam.ravel(), nu, beta - cum - X2 * nu[1:], [beta - X2 * nu[0]]])
    assert np.allclose(orthant, expect, rtol=0, atol=1e-12)
    r0, q = shape.nonneg, n + m
    for j in range(N):
        dP = inv_h * (P[j + 1] - P[j])
        for Pe in (P[j], P[j + 1]):
            L = np.block([[dP + A.T @ Pe + Pe @ A, Pe @ B], [B.T @ Pe, -np.diag(lam[j])]])
            got = _unsvec(s[r0 : r0 + shape.tq], q)
            assert np.allclose(got, -margin * np.eye(q) - M - L, rtol=0, atol=1e-12)
            r0 += shape.tq
    for j in range(N + 1):
        got = _unsvec(s[r0 : r0 + t], n)
        assert np.allclose(got, P[j] + nu[j] * PL - margin * np.eye(n), rtol=0, atol=1e-12)
        r0 += t
    assert r0 == shape.rows == len(b)


def test_every_constrained_slack_is_the_matrix_it_stands_for() -> None:
    """With forms G_j, each piece's slack is ``-margin I - M - L_j(P_e) - mu_j G_j`` and the
    orthant ends with mu; without them the data are the plain shape's, entry for entry."""
    n, m, N = 3, 2, 3
    rng = np.random.default_rng(11)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    PL = rng.normal(size=(n, n))
    PL = PL @ PL.T
    M = rng.normal(size=(n + m, n + m))
    M = M + M.T
    G = rng.normal(size=(N, n + m, n + m))
    G = G + np.transpose(G, (0, 2, 1))
    inv_h, hw, X2, margin = 1.3, rng.uniform(0.1, 2.0, size=m), 0.4, 1e-3
    plain, shape = StorageShape(n, m, N), StorageShape(n, m, N, constrained=True)
    mat0, b0, _ = plain.data(A, B, PL, inv_h, M, hw, X2, margin)
    mat1, b1, obj1 = shape.data(A, B, PL, inv_h, M, hw, X2, margin, G)
    assert shape.variables == plain.variables + N and shape.nonneg == plain.nonneg + N
    x = rng.normal(size=shape.variables)
    mu = x[shape.first_mu :]
    s0 = b0 - mat0 @ x[: plain.variables]
    s1 = b1 - mat1 @ x
    assert obj1 @ x == x[shape.beta]
    k0 = plain.nonneg
    assert np.allclose(s1[:k0], s0[:k0], rtol=0, atol=1e-12)
    assert np.allclose(s1[k0 : shape.nonneg], mu, rtol=0, atol=1e-12)
    r0, r1, q = k0, shape.nonneg, n + m
    for j in range(N):
        for _end in range(2):
            got = _unsvec(s1[r1 : r1 + shape.tq], q)
            want = _unsvec(s0[r0 : r0 + plain.tq], q) - mu[j] * G[j]
            assert np.allclose(got, want, rtol=0, atol=1e-11)
            r0, r1 = r0 + plain.tq, r1 + shape.tq
    assert np.allclose(s1[r1:], s0[r0:], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="forms"):
        shape.data(A, B, PL, inv_h, M, hw, X2, margin)


def _unsvec_P(v: np.ndarray, n: int) -> np.ndarray:
    """P_j from its variables: the upper triangle by columns, unscaled."""
    P = np.zeros((n, n))
    k = 0
    for c in range(n):
        for r in range(c + 1):
            P[r, c] = P[c, r] = v[k]
            k += 1
    return P


@pytest.fixture(scope="module")
def storage(storage_model: Any) -> Any:
    model, PL, horizon = storage_model
    assert horizon == HORIZON
    return model, PL


@pytest.mark.parametrize("phi, sign", [("phi_1", 1), ("phi_2", -1)])
def test_the_optimum_is_the_cvxpy_formulations(storage: Any, phi: str, sign: int) -> None:
    """The same storage LMI solved through cvxpy's canonicalisation of
    :class:`storage_program.Program` and through the direct data, both with FIRST's settings:
    optima within the solver's accuracy, and the direct answer passes the exact check. Measured
    here: the two differ by 2.4e-5 and 8.2e-5 (relative), while each lies 1.3e-3 and 4.3e-3
    above the optimum of a solve to tolerances of 1e-12 (where FIRST stops is the solver's
    accuracy); over the 249 solves of the paper study's ``mrac_smc`` certificate at dbar 2 the
    median difference was 5e-9."""
    model, PL = storage
    N = 4
    n, m = model.Af.shape[0], model.Bf.shape[1]
    M = sign * ds.quadratic_form(model, phi, exact=False)
    U, X = np.array([1.0, 0.01, 0.05]), 0.5
    hw, margin = (HORIZON / N) * U**2, 1e-9 * float(np.max(np.abs(M)))
    options = {**attempts.SOLVER_LIMITS["CLARABEL"], **attempts.FIRST[2]}
    prog = sp.Program(n, m, N)
    prog.A.value, prog.B.value, prog.PL.value = model.Af, model.Bf, PL
    prog.inv_h.value, prog.hweights.value, prog.X2.value = N / HORIZON, hw, X**2
    prog.M.value, prog.margin.value = M, margin
    solve(prog.problem, "CLARABEL", **options)
    assert prog.problem.status == "optimal"
    shape = StorageShape(n, m, N)
    sol = shape.solve(shape.data(model.Af, model.Bf, PL, N / HORIZON, M, hw, X**2, margin), options)
    assert sol.status == "Solved"
    value = max(X**2 * sol.nu[0], *(np.cumsum(sol.lam @ hw) + X**2 * sol.nu[1:]))
    assert value == pytest.approx(prog.problem.value, rel=1e-3)
    lam = np.maximum(sol.lam, 0.0) * (1 + 1e-7) + margin
    nu = np.maximum(sol.nu, 0.0) * (1 + 1e-7) + 1e-12
    assert ds.check_rate(model, phi, sign, sol.P, lam, nu, PL, HORIZON)


def test_the_certificates_load_without_cvxpy() -> None:
    """CLARABEL is called directly, so loading the certificates (and the storage solver) does
    not import cvxpy, whose import takes about 0.7 s; only an SCS fallback loads it."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import workbench.worstcase.certify.dispatch\n"
        "import workbench.worstcase.certify.adaptive.dissipation\n"
        "import workbench.worstcase.certify.adaptive.rate_solver\n"
        "print('cvxpy' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip() == "False"


def test_the_scs_fallback_goes_through_cvxpy(storage: Any) -> None:
    """SCS, the last attempt, is solved through the cvxpy formulation: it gives an answer of the
    right shapes, close to feasible by the float screen (measured here: a violation of 1.4e-5,
    which the screen refuses; a refused answer ends the chain, as it should)."""
    model, PL = storage
    rs = rsolve.RateSolver(model, PL, horizon=HORIZON, segments=4)
    M = ds.quadratic_form(model, "phi_1", exact=False)
    U, X = np.array([1.0, 0.01, 0.05]), 0.5
    used = np.ones(3, bool)
    given = sp.Weights((HORIZON / 4) * U**2, X**2)
    got = rs._attempt(0, given, M, used, 1e-9 * float(np.max(np.abs(M))), "SCS", {})
    assert got is not None
    P, lam, nu = got
    assert P.shape == (5, *model.Af.shape) and lam.shape == (4, 3) and nu.shape == (5,)
    assert rs.violation(M, P, lam, nu) < 1e-2
