"""The shared least-fixed-point iteration: it reaches the least fixed point from zero, and
reports an escape and the cap."""

from __future__ import annotations

import math

import pytest

from workbench.worstcase.certify.iteration import least_fixed_point


def close(new: float, x: float) -> bool:
    return abs(new - x) <= 1e-13 * max(1.0, new)


def test_reaches_the_least_fixed_point_from_zero() -> None:
    got = least_fixed_point(
        lambda S: (0.5 + 0.25 * S * S, S), 0.0, limit=10_000, escaped=math.isinf, converged=close
    )
    # 0.5 + S^2/4 = S at S = 2 - sqrt(2) (least) and 2 + sqrt(2); from 0 the iterates rise
    assert got.point == pytest.approx(2 - math.sqrt(2), rel=1e-10)
    assert not got.escaped and got.steps > 1 and got.info is not None


def test_escape_and_cap_give_no_point() -> None:
    grow = least_fixed_point(
        lambda S: (1 + 2 * S, None), 0.0, limit=100, escaped=lambda S: S > 1e6, converged=close
    )
    assert grow.point is None and grow.escaped and grow.last > 1e6
    capped = least_fixed_point(
        lambda S: (1 + 2 * S, None), 0.0, limit=5, escaped=lambda S: S > 1e6, converged=close
    )
    assert capped.point is None and not capped.escaped and capped.steps == 5
    assert capped.last == 31.0  # 1, 3, 7, 15, 31
