"""MRAC building blocks against direct polynomial evaluation and the printed laws."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from workbench.control.mrac import filter_realization, mrac_law, reference_realization, sign_rho
from workbench.errors import ParameterError
from workbench.plant.model import modal_plant
from workbench.study.model import load_study

POINTS = [0.3j, 1.0 + 2.0j, 7.5j, -0.4 + 11j]


@pytest.mark.parametrize("lam", [(1.0, 2.0), (1.0, 3.0, 2.0), (1.0, 6.0, 11.0, 6.0)])
def test_filter_realizes_alpha_over_lambda(lam: tuple[float, ...]) -> None:
    F, g = filter_realization(lam)
    m = len(lam) - 1
    for s in POINTS:
        got = np.linalg.solve(s * np.eye(m) - F, g)
        alpha = np.array([s ** (m - 1 - i) for i in range(m)])
        assert np.allclose(got, alpha / np.polyval(lam, s), rtol=1e-12, atol=0)
    if lam == (1.0, 2.0):  # eq 36: F = -2, g = 1
        assert F.tolist() == [[-2.0]] and g.tolist() == [1.0]


@pytest.mark.parametrize(
    ("num", "den"), [((1.0,), (1.0, 1.0, 101.0)), ((3.0, 2.0), (1.0, 4.0, 5.0, 2.0))]
)
def test_reference_realizes_wm(num: tuple[float, ...], den: tuple[float, ...]) -> None:
    A, B, C, labels = reference_realization(num, den)
    for s in POINTS:
        got = C @ np.linalg.solve(s * np.eye(len(B)) - A, B)
        assert got == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-12)
    if num == (1.0,):
        assert labels == ("ym", "ym_dot") and C.tolist() == [1.0, 0.0]


def test_bad_realizations_are_parameter_errors() -> None:
    with pytest.raises(ParameterError, match="mrac.lambda_den"):
        filter_realization((2.0, 1.0))
    with pytest.raises(ParameterError, match="strictly proper"):
        reference_realization((1.0, 0.0, 1.0), (1.0, 1.0, 101.0))


def _plant(b: float):
    return modal_plant(
        name="design",
        omegas=np.array([9.0]),
        zetas=np.array([0.01]),
        b_modal=np.array([b]),
        c_modal=np.array([2.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


def test_sign_of_rho_comes_from_the_plant() -> None:
    mrac = load_study().mrac
    assert sign_rho(_plant(1.0), mrac) == 1
    assert sign_rho(_plant(-1.0), mrac) == -1
    flipped = mrac.model_copy(update={"reference_num": (-1.0,)})
    assert sign_rho(_plant(-1.0), flipped) == 1


def test_mrac_law_is_eqs_30_31() -> None:
    rng = np.random.default_rng(0)
    theta, w, phi = (rng.normal(size=4) for _ in range(3))
    e1, gamma = 0.37, np.array([18.0, 10.0, 10.0, 10.0])
    for sign in (1, -1):
        u_p, theta_dot = mrac_law(ca.DM(theta), ca.DM(w), ca.DM(phi), ca.DM(e1), gamma, sign)
        expected_u = theta @ w - phi @ np.diag(gamma) @ phi * e1 * sign
        assert float(ca.evalf(u_p)) == pytest.approx(expected_u, rel=1e-14)
        assert np.allclose(np.array(ca.evalf(theta_dot)).ravel(), -gamma * e1 * phi * sign)
