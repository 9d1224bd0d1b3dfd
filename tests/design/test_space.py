"""Design points map onto study fields and back."""

from __future__ import annotations

import math

import pytest

from workbench.design.space import apply, bounds, current, free, overrides, point, rounded
from workbench.study.model import load_study


def test_current_point_of_the_paper() -> None:
    p = current(load_study())
    assert p["p0"] == 1.0
    assert p["omega_m"] == pytest.approx(math.sqrt(101.0), rel=1e-15)
    assert 2 * p["zeta_m"] * p["omega_m"] == pytest.approx(1.0, rel=1e-15)  # b1 = 1
    assert p["gamma_scale"] == 1.0 and p["theta0_scale"] == 1.0


def test_apply_sets_every_mapped_field() -> None:
    study = load_study()
    v = current(study)
    v.update(p0=0.5, zeta_m=0.2, omega_m=8.0, eta=3.0, gamma_scale=2.0, theta0_scale=0.5)
    s = apply(study, v)
    assert s.mrac.p0 == 0.5
    assert s.mrac.reference_den == pytest.approx((1.0, 2 * 0.2 * 8.0, 64.0), rel=1e-15)
    assert s.mrac.gamma == pytest.approx(tuple(2 * g for g in study.mrac.gamma))
    assert s.mrac.theta0 == pytest.approx(tuple(0.5 * t for t in study.mrac.theta0))
    assert s.smc.eta == 3.0
    assert all(s.eta_for(name) == 3.0 for name in s.scenarios)  # the figures show the design
    assert current(s)["zeta_m"] == pytest.approx(0.2, rel=1e-14)


def test_free_parameters_and_rounded_points() -> None:
    study = load_study()
    names = free(study)
    assert names == ["p0", "zeta_m", "lam", "eta", "a", "gamma_scale"]
    assert len(bounds(study)) == len(names)
    x = [0.123456, 0.2, 5.0, 1.0, 1.0, 1.0]
    assert point(study, x)["p0"] == rounded(0.123456) == 0.1235
    assert set(overrides(study, point(study, x))) >= {"mrac.p0", "smc.eta"}
