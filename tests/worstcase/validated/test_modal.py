"""Modal enclosures of impulse responses against closed forms, float matrix exponentials and the
flow-based enclosures, and the cases where they must give way to the flows."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from flint import arb

from workbench.worstcase.validated.enclosures import PRECISION, Response, working_precision
from workbench.worstcase.validated.l1 import forget_kept, l1_upper
from workbench.worstcase.validated.modal import ModalResponse, modal_response

T = 5.0


def _system(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A stable system with lightly damped complex pairs and a real pole (distinct eigenvalues),
    in a random basis."""
    rng = np.random.default_rng(seed)
    blocks = []
    for k in range(n // 2):
        sigma, omega = 0.05 + 0.3 * rng.random(), 2.0 + 6.0 * k + rng.random()
        blocks.append(np.array([[-sigma, omega], [-omega, -sigma]]))
    if n % 2:
        blocks.append(np.array([[-1.0 - rng.random()]]))
    J = sla.block_diag(*blocks)
    V = np.eye(n) + 0.3 * rng.normal(size=(n, n))
    A = V @ J @ np.linalg.inv(V)
    return A, rng.normal(size=(n, 1)), rng.normal(size=(1, n))


def _h(A: np.ndarray, B: np.ndarray, C: np.ndarray, t: float, order: int = 0) -> float:
    return float((C @ np.linalg.matrix_power(A, order) @ sla.expm(A * t) @ B).item())


def _contains(ball: arb, value: float, tol: float) -> bool:
    """Whether *value* lies in *ball* widened by *tol* (the float reference's own error)."""
    return bool((ball + arb(0, tol)).contains(arb(value)))


def _modal(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> ModalResponse:
    got = modal_response(A, B, C)
    assert got is not None
    return got


@pytest.mark.parametrize(("seed", "n"), [(0, 2), (1, 3), (2, 5)])
def test_point_values_and_derivatives_contain_the_float_exponential(seed: int, n: int) -> None:
    A, B, C = _system(seed, n)
    with working_precision(PRECISION):
        resp = _modal(A, B, C)
        for t in (0.0, 0.3, 1.7, T):
            for order in (0, 1):
                ball = resp.value(t, order)
                ref = _h(A, B, C, t, order)
                assert _contains(ball, ref, 1e-11 * (1 + abs(ref)))
                assert float(ball.rad()) < 1e-20 * (1 + abs(ref))


@pytest.mark.parametrize(("seed", "n"), [(3, 2), (4, 4)])
def test_piece_enclosures_contain_every_sampled_value(seed: int, n: int) -> None:
    A, B, C = _system(seed, n)
    with working_precision(PRECISION):
        resp = _modal(A, B, C)
        for a, b in [(0.0, 0.05), (0.4, 0.9), (2.0, 2.001), (3.0, T)]:
            for order in (0, 1):
                ball = resp.enclose(a, b, order)
                for t in np.linspace(a, b, 41):
                    ref = _h(A, B, C, float(t), order)
                    assert _contains(ball, ref, 1e-11 * (1 + abs(ref)))


def test_piece_enclosures_agree_with_the_flow_enclosures() -> None:
    """Both enclosures hold the same function: on narrow pieces they overlap and have radii far
    below the function's size."""
    A, B, C = _system(5, 4)
    with working_precision(PRECISION):
        modal, flow = _modal(A, B, C), Response(A, B, C, T)
        for a in np.linspace(0.0, T - 0.01, 23):
            a = float(a)
            m, f = modal.enclose(a, a + 0.01), flow.enclose(a, a + 0.01)
            assert m.overlaps(f)
            pm, pf = modal.primitive(a), flow.primitive(a)
            assert pm.overlaps(pf) and float(pm.rad()) < 1e-20


def test_primitive_is_the_closed_form_of_a_damped_oscillator() -> None:
    # h(t) = e^{-s t} sin(w t): int_0^t h = (w - e^{-s t} (s sin wt + w cos wt)) / (s^2 + w^2)
    s, w = 0.2, 3.0
    A = np.array([[-s, w], [-w, -s]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    with working_precision(PRECISION):
        resp = _modal(A, B, C)
        for t in (0.0, 0.5, 2.0, T):
            exact = (w - math.exp(-s * t) * (s * math.sin(w * t) + w * math.cos(w * t))) / (
                s * s + w * w
            )
            assert _contains(resp.primitive(t), exact, 1e-14)


@pytest.mark.parametrize(
    "A",
    [
        np.array([[-1.0, 1.0], [0.0, -1.0]]),  # a Jordan block: no basis of eigenvectors
        np.array([[0.0, 1.0], [0.0, -2.0]]),  # an integrator: the primitive divides by 0
        np.array([[-1.0, 0.0], [0.0, -1.0]]),  # a repeated eigenvalue
    ],
)
def test_no_modal_form_where_the_eigenvalues_cannot_be_isolated(A: np.ndarray) -> None:
    with working_precision(PRECISION):
        assert modal_response(A, np.array([[1.0], [1.0]]), np.array([[1.0, 1.0]])) is None


def test_the_flow_answers_where_there_is_no_modal_form() -> None:
    # h(t) = t e^{-t}: its l1 norm on [0, T] is 1 - (1 + T) e^{-T}, through the flows
    forget_kept()
    res = l1_upper(np.array([[-1.0, 1.0], [0.0, -1.0]]), [0.0, 1.0], [1.0, 0.0], horizon=T)
    exact = 1 - (1 + T) * math.exp(-T)
    assert res.lower is not None and res.upper is not None
    assert res.lower <= exact <= res.upper and res.upper - res.lower < 1e-12


@pytest.mark.parametrize(("seed", "n"), [(6, 3), (7, 4), (8, 6)])
def test_norms_through_modes_and_through_flows_bracket_each_other(
    seed: int, n: int, request: pytest.FixtureRequest
) -> None:
    """The two enclosures give two proven brackets of one number: each lower bound is below the
    other's upper bound, and the two agree to the width of their brackets."""
    A, B, C = _system(seed, n)
    forget_kept()
    modal = l1_upper(A, B, C, horizon=4 * T)
    forget_kept()
    request.getfixturevalue("flows_only")
    flow = l1_upper(A, B, C, horizon=4 * T)
    for r in (modal, flow):
        assert r.certified and r.lower is not None and r.upper is not None
    assert modal.lower <= flow.upper and flow.lower <= modal.upper  # type: ignore[operator]
    assert modal.upper == pytest.approx(flow.upper, rel=1e-11)
    assert modal.upper - modal.lower <= 1e-11 * modal.upper  # type: ignore[operator]
