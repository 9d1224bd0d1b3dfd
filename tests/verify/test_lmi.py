"""KYP margin LMIs: agreement with the exact frequency-domain test, analytic P, re-checks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from workbench.errors import ParameterError
from workbench.verify.lmi import kyp_lmi, recheck
from workbench.verify.realisation import Triple, balanced, minimal, project_equality, triple
from workbench.verify.spr import spr_test

# (num, den, SPR, PR), strictly proper textbook cases (as in test_spr.py)
CASES = [
    ([1, 1], [1, 2, 2], True, True),
    ([1], [1, 1], True, True),
    ([1], [1, 0], False, True),
    ([1, 0], [1, 0, 1], False, True),
    ([1, 1], [1, 1, 101], False, True),
    ([1], [1, 1, 1], False, False),
    ([1, -1], [1, 4, 4], False, False),
    ([1, 2], [1, 1, 101], False, False),
    ([1, 3], [1, -1, 2], False, False),
]


def ss(num: list[float], den: list[float]) -> Triple:
    A, B, C, _ = sig.tf2ss(num, den)
    return triple(A, B, C.T)


def fd(num: list[float], den: list[float], strict: bool) -> str | None:
    r = spr_test(num, den)
    if strict:
        return None if r.spr else r.reason
    return None if r.pr else "not PR"


PROPER_STRICT = CASES


@pytest.mark.parametrize("num,den,spr,pr", PROPER_STRICT)
@pytest.mark.parametrize("strict", [True, False])
def test_kyp_agrees_with_frequency_domain(
    num: list[float], den: list[float], spr: bool, pr: bool, strict: bool
) -> None:
    """Strict LMI holds iff SPR, non-strict iff PR; with the exact certificate, decided."""
    res = kyp_lmi(ss(num, den), strict=strict, not_certified_by_fd=fd(num, den, strict))
    expected = spr if strict else pr
    assert res.verdict == ("holds" if expected else "fails"), res.reason


@pytest.mark.parametrize("num,den,spr,pr", PROPER_STRICT)
def test_lmi_alone_never_wrong(num: list[float], den: list[float], spr: bool, pr: bool) -> None:
    """Without the frequency-domain certificate: holds only if SPR, fails only if not SPR."""
    res = kyp_lmi(ss(num, den), strict=True)
    if res.verdict == "holds":
        assert spr
    if res.verdict == "fails":
        assert not spr
    if pr and not spr:  # boundary cases: margin ~ 0, no certificate either way
        assert res.verdict == "inconclusive"
    margins = [r.margin for r in res.runs if r.margin is not None]
    if len(margins) == 2:
        assert abs(margins[0] - margins[1]) <= 1e-5 * max(1.0, abs(margins[0]))


def test_analytic_p_for_the_paper_boundary_case() -> None:
    """(s+1)/(s^2+s+101): P = [[102, 1], [1, 1]] gives Q = diag(202, 0) (by hand)."""
    sys = triple([[0.0, 1.0], [-101.0, -1.0]], [0.0, 1.0], [1.0, 1.0])
    P = np.array([[102.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(-(P @ sys.A + sys.A.T @ P), np.diag([202.0, 0.0]), atol=1e-12)
    assert recheck(sys, P, strict=False)["passes"]
    assert not recheck(sys, P, strict=True)["passes"]
    res = kyp_lmi(sys, strict=False)
    assert res.verdict == "holds"
    assert np.linalg.norm(res.P @ sys.B - sys.C) <= 1e-10


def test_dual_bound_is_an_upper_bound() -> None:
    """Weak duality: the re-checked dual bound is >= the primal optimum (both solvers)."""
    res = kyp_lmi(ss([1.0], [1.0, 1.0, 1.0]), strict=True)
    for run in res.runs:
        assert run.dual_bound is not None and run.margin is not None
        assert run.dual_bound >= run.margin - 1e-7
        assert run.dual_bound < 0


def test_non_minimal_realisation() -> None:
    """1/(s+1) with an extra uncontrollable stable mode and an unobservable one: still SPR."""
    A = np.diag([-1.0, -3.0, -5.0])
    B = np.array([1.0, 0.0, 1.0])
    C = np.array([1.0, 1.0, 0.0])
    sys = triple(A, B, C)
    red, dims = minimal(sys)
    assert dims == {"n": 3, "controllable": 2, "minimal": 1}
    for s in (0.5j, 2j, 1.0 + 1j):
        assert red.tf_at(s) == pytest.approx(1 / (s + 1), rel=1e-12)
        assert sys.tf_at(s) == pytest.approx(1 / (s + 1), rel=1e-12)
    assert kyp_lmi(sys, strict=True).verdict == "holds"


def test_balanced_and_projection_preserve_the_problem() -> None:
    sys = ss([1.0, 0.5], [1.0, 1.0, 101.0])
    scaled, M = balanced(sys)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(2, 2))
    Pp = project_equality(X @ X.T + np.eye(2), scaled.B, scaled.C)
    np.testing.assert_allclose(Pp @ scaled.B, scaled.C, atol=1e-12)
    P = M.T @ Pp @ M  # maps P' B' = C' back to P B = C
    np.testing.assert_allclose(P @ sys.B, sys.C, rtol=1e-10, atol=1e-10)


def test_mismatched_dimensions() -> None:
    with pytest.raises(ParameterError, match="matching dimensions"):
        triple(np.eye(3), np.ones(2), np.ones(3))
    with pytest.raises(ParameterError, match="square"):
        triple(np.ones((2, 3)), np.ones(2), np.ones(2))


def test_exact_rational_check() -> None:
    """Exact decisions: the analytic boundary P (Q psd, singular), a strict SPR certificate."""
    from workbench.verify.exact import exact_check

    sys = triple([[0.0, 1.0], [-101.0, -1.0]], [0.0, 1.0], [1.0, 1.0])
    r = exact_check(sys.A, sys.B, sys.C, np.array([[102.0, 1.0], [1.0, 1.0]]))
    assert r == {"P": "pd", "Q": "psd", "equality_exact": True}
    assert exact_check(sys.A, sys.B, sys.C, np.array([[1.0, 1.0], [1.0, 1.0]]))["P"] == "psd"
    strict = kyp_lmi(ss([1.0, 0.5], [1.0, 1.0, 101.0]), strict=True)
    assert strict.exact is not None and strict.exact["certified"]


def test_a_forked_worker_solves_after_its_parent_did() -> None:
    """CLARABEL's thread pool does not survive fork: lmi.solve keeps it on one thread."""
    import os
    import time

    import cvxpy as cp

    from workbench.verify.lmi import solve

    n = 40
    M = np.random.default_rng(0).normal(size=(n, n))
    M = M @ M.T

    def value() -> float:
        X = cp.Variable((n, n), symmetric=True)
        prob = cp.Problem(cp.Minimize(cp.trace(M @ X)), [X >> np.eye(n)])
        solve(prob, "CLARABEL")
        return float(prob.value)

    expected = value()
    assert expected == pytest.approx(float(np.trace(M)), rel=1e-6)  # X = I is optimal
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os._exit(0 if abs(value() - expected) <= 1e-6 * expected else 1)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0
            return
        time.sleep(0.05)
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    pytest.fail("the forked solve did not finish in 120 s")
