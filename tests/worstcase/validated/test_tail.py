"""The l1 norm over [0, inf): validated finite part plus a proven exponential tail."""

from __future__ import annotations

import math

import numpy as np
import scipy.integrate as si
import scipy.linalg as sla

from workbench.worstcase.validated.tail import TAIL_SHARE, l1_infinite, tail_bound


def _oscillator(sigma: float, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """h(t) = exp(-sigma t) sin(omega t) / omega."""
    A = np.array([[0.0, 1.0], [-(sigma**2 + omega**2), -2.0 * sigma]])
    return A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])


def test_first_order_norm_is_one_over_a() -> None:
    a = 0.7
    got = l1_infinite(np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]), horizon=5.0)
    assert got.certified and got.upper is not None
    assert 1.0 / a <= got.upper <= (1.0 / a) * (1.0 + 2.0 * TAIL_SHARE)
    assert got.lower is not None and got.lower <= 1.0 / a


def test_damped_oscillator_matches_the_half_period_series() -> None:
    """int_0^inf e^{-s t}|sin w t| dt = w / (s^2 + w^2) coth(pi s / (2 w)), divided by w."""
    sigma, omega = 0.05, 6.0
    exact = 1.0 / (sigma**2 + omega**2) / math.tanh(math.pi * sigma / (2.0 * omega))
    got = l1_infinite(*_oscillator(sigma, omega), horizon=20.0)
    assert got.certified and got.upper is not None
    assert exact <= got.upper <= exact * (1.0 + 2.0 * TAIL_SHARE)
    assert got.details["finite_horizon_s"] > 20.0  # lightly damped: the horizon was lengthened


def test_the_tail_bound_lies_above_the_tail_of_a_random_stable_system() -> None:
    rng = np.random.default_rng(3)
    M = rng.normal(size=(4, 4))
    A = M - (np.max(np.linalg.eigvals(M).real) + 0.3) * np.eye(4)
    B, C = rng.normal(size=(4, 1)), rng.normal(size=(1, 4))
    T = 2.0
    numeric, _ = si.quad(
        lambda t: abs((C @ sla.expm(A * t) @ B)[0, 0]), T, 80.0, limit=400, epsabs=1e-13
    )
    tail = tail_bound(A, B, C, T)
    assert tail.upper is not None and tail.upper >= numeric


def test_an_unstable_or_marginal_loop_has_no_bound_for_all_t() -> None:
    for A in (np.array([[0.1]]), np.array([[0.0, 1.0], [-4.0, 0.0]])):
        B, C = np.ones((A.shape[0], 1)), np.ones((1, A.shape[0]))
        got = l1_infinite(A, B, C, horizon=1.0)
        assert not got.certified and got.upper is None and "Hurwitz" in (got.reason or "")
        assert tail_bound(A, B, C, 1.0).upper is None
