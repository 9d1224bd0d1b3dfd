"""The sector bound rho(S), written once: the float and the ball versions agree with each other
and with a dense numeric maximisation of the remainder."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from flint import arb
from scipy.optimize import minimize_scalar

from workbench.worstcase.certify.sector import critical_point, rho_ball, rho_float

GRID_S = (0.0, 0.05, 0.5, 1.7, 3.0, 20.0)
GRID_C = (0.0, 0.1, 0.3, 0.5, 0.9, 0.99, 1.0)
GAINS = ((4.0, 0.5), (0.2, 7.0))  # (eta, a)


def dense_max(S: float, c: float, eta: float, a: float) -> float:
    """``max_{|s| <= S} |c eta a s - eta tanh(a s)|``: a grid of 20001 points, then Brent on the
    best grid cell (the remainder is odd, so [0, S] suffices)."""
    if S == 0:
        return 0.0

    def r(s: float) -> float:
        return abs(c * eta * a * s - eta * math.tanh(a * s))

    s = np.linspace(0.0, S, 20001)
    vals = np.abs(c * eta * a * s - eta * np.tanh(a * s))
    i = int(np.argmax(vals))
    lo, hi = s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)]
    best = minimize_scalar(
        lambda t: -r(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-14 * max(1.0, S)}
    )
    return max(float(vals[i]), -float(best.fun), r(S))


@pytest.mark.parametrize(("eta", "a"), GAINS)
def test_float_and_ball_rho_agree_and_match_a_dense_maximisation(eta: float, a: float) -> None:
    for c in GRID_C:
        for S in GRID_S:
            f = rho_float(S, c, eta, a)
            b = rho_ball(arb(S), c, eta, a)
            want = dense_max(S, c, eta, a)
            assert f == pytest.approx(want, rel=1e-9, abs=1e-300), (S, c)
            # the ball (exact inputs) contains the float value up to its own rounding
            widened = b + arb(0, 8 * math.ulp(max(f, 1e-300)))
            assert widened.contains(arb(f)), (S, c, f, b)
            assert float(b.upper()) >= want * (1 - 1e-12), (S, c)  # a sound upper bound
            assert b.rad() <= 1e-12 * (1 + abs(float(b.mid()))), (S, c)  # and a tight one


def test_ball_rho_takes_exact_fractions() -> None:
    """The adaptive model's c, eta, a are Fractions; the ball is the same as from their floats
    when those are the same numbers."""
    c, eta, a = Fraction(1, 2), Fraction(3, 4), Fraction(5, 2)
    got = rho_ball(arb(2.0), c, eta, a)
    same = rho_ball(arb(2.0), 0.5, 0.75, 2.5)
    assert got.mid() == same.mid() and got.rad() == same.rad()
    assert got.contains(arb(rho_float(2.0, 0.5, 0.75, 2.5)))


def test_the_critical_point_is_where_the_derivative_vanishes() -> None:
    for c in (0.1, 0.5, 0.9):
        x = critical_point(c)
        assert 1 / math.cosh(x) ** 2 == pytest.approx(c, rel=1e-12)
