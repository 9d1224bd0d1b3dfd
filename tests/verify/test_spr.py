"""Exact SPR/PR test against textbook cases, numpy roots and direct evaluation."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from workbench.errors import ParameterError
from workbench.verify.spr import count_roots_positive, even_part, spr_test

# (num, den, SPR, PR): Ioannou & Sun / Khalil textbook examples
CASES = [
    ([1, 1], [1, 2, 2], True, True),  # (s+1)/(s^2+2s+2): SPR
    ([1], [1, 1], True, True),  # 1/(s+1): SPR
    ([2, 1], [1, 1], True, True),  # (2s+1)/(s+1), relative degree 0
    ([1], [1, 0], False, True),  # 1/s: PR, not SPR
    ([1, 0], [1, 0, 1], False, True),  # s/(s^2+1): PR, not SPR
    ([1, 1], [1, 1, 101], False, True),  # the paper's W_m (s + p0): PR, not SPR
    ([1], [1, 1, 1], False, False),  # relative degree 2: not PR
    ([1, -1], [1, 4, 4], False, False),  # (s-1)/(s+2)^2: Re < 0 at low frequency
    ([1, 2], [1, 1, 101], False, False),  # p0 > b1: Re < 0 above ~14 rad/s
    ([1, 3], [1, -1, 2], False, False),  # unstable
    ([1], [1, 0, 1], False, False),  # 1/(s^2+1): residue at j is imaginary
]


@pytest.mark.parametrize("num,den,spr,pr", CASES)
def test_textbook(num: list[float], den: list[float], spr: bool, pr: bool) -> None:
    r = spr_test(num, den)
    assert (r.spr, r.pr) == (spr, pr), r.reason


@pytest.mark.parametrize("num,den,spr,pr", CASES)
def test_even_part_matches_direct_evaluation(
    num: list[float], den: list[float], spr: bool, pr: bool
) -> None:
    """E(w^2) = Re[N(jw) D(-jw)] evaluated with complex numpy arithmetic."""
    E = [float(c) for c in even_part([Fraction(c) for c in num], [Fraction(c) for c in den])]
    for w in (0.0, 0.3, 1.0, 7.0, 40.0):
        direct = (np.polyval(num, 1j * w) * np.polyval(den, -1j * w)).real
        assert np.polyval(E, w * w) == pytest.approx(direct, rel=1e-12, abs=1e-12)


def test_high_frequency_limit_matches_large_w() -> None:
    """lim w^2 Re G(jw) against w = 1e5 for a relative-degree-1 SPR function."""
    num, den = [1.0, 0.5], [1.0, 1.0, 101.0]
    r = spr_test(num, den)
    w = 1e5
    approx = w * w * (np.polyval(num, 1j * w) / np.polyval(den, 1j * w)).real
    assert r.high_frequency == pytest.approx(0.5, rel=1e-14)
    assert approx == pytest.approx(0.5, rel=1e-6)


def test_boundary_is_exact() -> None:
    """b1 - p0 = 0 exactly: not SPR; the smallest representable step inside: SPR."""
    assert not spr_test([1.0, 1.0], [1.0, 1.0, 101.0]).spr
    assert spr_test([1.0, np.nextafter(1.0, 0.0)], [1.0, 1.0, 101.0]).spr


@pytest.mark.parametrize("seed", range(6))
def test_sturm_count_against_constructed_roots(seed: int) -> None:
    """Polynomials built from known rational roots: count of positive ones is exact."""
    rng = np.random.default_rng(seed)
    roots = [
        Fraction(int(k), int(d))
        for k, d in zip(rng.integers(-9, 10, 5), rng.integers(1, 5, 5), strict=False)
    ]
    poly = [Fraction(1)]
    for r in roots:
        poly = [a - r * b for a, b in zip(poly + [Fraction(0)], [Fraction(0)] + poly, strict=False)]
    assert count_roots_positive(poly) == len({r for r in roots if r > 0})


@pytest.mark.parametrize("seed", range(8))
def test_hurwitz_against_numpy_roots(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    den = np.concatenate([[1.0], rng.uniform(-1, 4, 3)])
    expected = bool(np.all(np.roots(den).real < 0))
    assert spr_test([1.0, 1.0], den).hurwitz == expected


def test_improper_rejected() -> None:
    with pytest.raises(ParameterError, match="proper"):
        spr_test([1, 0, 0], [1, 1])
