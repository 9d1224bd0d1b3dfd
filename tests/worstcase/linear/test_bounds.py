"""Analytic bounds against closed-form impulse responses and frequency responses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from workbench.worstcase.linear import bounds

CASES = [(6.0, 0.05, 2.0, 0.5, 1.0), (10.0, 0.02, 1.0, 1.0, 3.0), (3.0, 0.3, 1.0, 2.0, 0.5)]


@pytest.mark.parametrize("case", CASES)
def test_l1_continuous_matches_half_period_sum(case: tuple[float, ...], fake: Any) -> None:
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    for horizon in (0.7, 4.0):
        exact = fake.l1(*case, T=horizon)
        assert bounds.l1_continuous(lin, horizon=horizon) == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("case", CASES)
def test_l1_grid_below_and_converging_to_continuous(case: tuple[float, ...], fake: Any) -> None:
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    exact = fake.l1(*case, T=3.0)
    coarse, sign = bounds.l1_grid(lin, horizon=3.0, grid=0.01)
    fine, _ = bounds.l1_grid(lin, horizon=3.0, grid=0.001)
    assert coarse <= fine <= exact * (1 + 1e-12)
    assert exact - fine < 0.05 * (exact - coarse) + 1e-12  # error O(grid^2)
    assert sign.shape == (300,) and set(np.unique(sign)) <= {-1.0, 0.0, 1.0}


def test_grid_worst_signal_is_sign_of_reversed_impulse_response(fake: Any) -> None:
    case = CASES[0]
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    _, sign = bounds.l1_grid(lin, horizon=2.0, grid=0.01)
    sigma, wd = fake.closed_form(*case)
    mid = 2.0 - (np.arange(200) + 0.5) * 0.01  # T - t at the cell midpoints
    h = np.exp(-sigma * mid) * np.sin(wd * mid)
    clear = np.abs(np.sin(wd * mid)) > 0.05  # away from the zero crossings
    assert np.array_equal(sign[clear], np.sign(h[clear]))


@pytest.mark.parametrize("case", CASES[:2])
def test_hinf_matches_resonance_peak(case: tuple[float, ...], fake: Any) -> None:
    omega, zeta, b, c, k = case
    lin = bounds.linearise(fake.loop(*case))
    assert lin is not None
    wn = math.sqrt(omega**2 + b * c * k)
    z = zeta * omega / wn
    peak = b * c / (2 * z * wn**2 * math.sqrt(1 - z**2))
    value, w = bounds.hinf_norm(lin)
    assert value == pytest.approx(peak, rel=1e-9)
    assert w == pytest.approx(wn * math.sqrt(1 - 2 * z**2), rel=1e-6)


def test_hinf_overdamped_peaks_at_zero_frequency(fake: Any) -> None:
    lin = bounds.linearise(fake.loop(2.0, 0.9, 1.0, 1.0, 0.0))
    assert lin is not None
    value, w = bounds.hinf_norm(lin)
    assert value == pytest.approx(1.0 / 4.0, rel=1e-9) and w == pytest.approx(0.0, abs=1e-6)


def test_adaptive_loop_is_not_linear(fake: Any) -> None:
    assert bounds.linearise(fake.loop(adaptive=True)) is None


def test_linear_bounds_energy_uses_smaller_energy(fake: Any) -> None:
    lin = bounds.linearise(fake.loop())
    assert lin is not None
    full = bounds.linear_bounds(lin, dbar=2.0, horizon=1.0, grid=0.01, energy_bound=None)
    capped = bounds.linear_bounds(lin, dbar=2.0, horizon=1.0, grid=0.01, energy_bound=0.5)
    assert full["energy"] == pytest.approx(full["hinf"] ** 2 * 4.0, rel=1e-12)
    assert capped["energy"] == pytest.approx(full["hinf"] ** 2 * 0.5, rel=1e-12)
    assert full["peak"] == pytest.approx(2.0 * fake.l1(*CASES[0], T=1.0), rel=1e-9)
