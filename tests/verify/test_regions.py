"""SPR region against its formula; the common-P obstruction against its closed form."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.control.matching import error_model
from workbench.plant.model import modal_plant
from workbench.study.model import load_study
from workbench.verify.regions import (
    common_p_obstruction,
    corner_plants,
    design_point,
    largest_quadratic_stability,
    quadratic_stability,
    spr_region,
)


def plant():  # type: ignore[no-untyped-def]
    return modal_plant(
        name="design",
        omegas=np.array([8.8]),
        zetas=np.array([0.01]),
        b_modal=np.array([-5.7e-5]),
        c_modal=np.array([-7326.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


def test_region_equals_formula() -> None:
    r = spr_region(
        p0=np.array([0.3, 1.0, 2.5]),
        zeta_m=np.linspace(0.01, 0.3, 7),
        omega_m=np.array([3.0, 10.0, 25.0]),
    )
    assert r["mismatches"] == 0
    assert 0 < r["spr"].mean() < 1


def test_paper_design_is_on_the_boundary() -> None:
    d = design_point(load_study().mrac)
    assert d["margin"] == 0.0
    assert 2 * d["zeta_m"] * d["omega_m"] == pytest.approx(1.0, rel=1e-14)


def test_b1_spread_closed_form() -> None:
    """B_1 changes only in the w1 row, by theta4* times the change of a1 = 2 zeta omega."""
    p, m = plant(), load_study().mrac
    ob = common_p_obstruction(p, m, 0.2)
    w0, z0 = 8.8, 0.01
    a1 = [2 * z0 * sz * w0 * sw for sw in (0.8, 1.2) for sz in (0.8, 1.2)]
    expected = ob["theta4_star"] * max(abs(a - 2 * z0 * w0) for a in a1)
    assert ob["impossible"]
    assert ob["max_norm_B1_difference"] == pytest.approx(expected, rel=1e-9)


def test_corner_plants_cover_the_box() -> None:
    p = plant()
    corners = corner_plants(p, 0.2)
    a0 = sorted({c.natural_frequencies_rad_s[0] ** 2 for c in corners})
    a1 = sorted({2 * c.damping_ratios[0] * c.natural_frequencies_rad_s[0] for c in corners})
    assert a0[0] == pytest.approx((0.8 * 8.8) ** 2) and a0[-1] == pytest.approx((1.2 * 8.8) ** 2)
    assert a1[0] == pytest.approx(2 * 0.01 * 8.8 * 0.64)
    assert a1[-1] == pytest.approx(2 * 0.01 * 8.8 * 1.44)


def test_quadratic_stability_nominal_and_bisection() -> None:
    p, m = plant(), load_study().mrac
    assert quadratic_stability(p, m, 0.0)["holds"]
    # the nominal loop is A_c itself: Hurwitz, eigenvalues of Lambda Z_p Lambda_0 R_m
    assert np.max(np.linalg.eigvals(error_model(p, m).A_c).real) == pytest.approx(-0.5)
    res = largest_quadratic_stability(p, m, upper=0.5, iterations=5)
    lo, hi = res["bracket"]
    assert hi - lo <= 0.5 / 2**5 + 1e-12
    if lo > 0:
        assert quadratic_stability(p, m, lo)["holds"]
    assert not quadratic_stability(p, m, hi)["holds"]
