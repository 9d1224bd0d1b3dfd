"""theta* and the error model against hand-derived formulas and independent transfer functions."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.control.matching import error_model, theta_star
from workbench.errors import ParameterError
from workbench.plant.model import Plant, modal_plant
from workbench.study.model import Mrac, load_study

TOL = 1e-8


def one_mode(omega: float = 10.3, zeta: float = 0.01, k_p: float = 0.7) -> Plant:
    return modal_plant(
        name="design",
        omegas=np.array([omega]),
        zetas=np.array([zeta]),
        b_modal=np.array([k_p]),
        c_modal=np.array([1.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


def mrac(**changes: object) -> Mrac:
    return load_study().mrac.model_copy(update=changes)


def tf_at(A: np.ndarray, B: np.ndarray, C: np.ndarray, s: complex) -> complex:
    """C^T (sI - A)^{-1} B by a linear solve (independent of any polynomial conversion)."""
    x = np.linalg.solve(s * np.eye(A.shape[0]) - A, B.reshape(-1))
    return complex(C.reshape(-1) @ x)


POINTS = [0.3j, 1j, 10j, 10.3j, 100j, 0.5 + 2j, -0.7 + 5j]


@pytest.mark.parametrize("omega,zeta,k_p", [(10.3, 0.01, 0.7), (5.0, 0.2, -3.0), (60.0, 0.0, 1e-3)])
def test_theta_star_matches_hand_formula(omega: float, zeta: float, k_p: float) -> None:
    """n = 2, Lambda = s + lam: closed form of the module docstring, derived by hand."""
    m = mrac()
    th = theta_star(one_mode(omega, zeta, k_p), m)
    a1, a0 = 2 * zeta * omega, omega**2
    b1, b0 = m.reference_den[1], m.reference_den[2]
    lam = m.lambda_den[1]
    t1 = a1 - b1
    t3 = (lam * (a1 - b1) + a0 - b0 - t1 * a1) / k_p
    t2 = (lam * (a0 - b0) - t1 * a0 - lam * k_p * t3) / k_p
    t4 = m.reference_num[0] / k_p
    np.testing.assert_allclose(th, [t1, t2, t3, t4], rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("k_p", [0.7, -2.0])
def test_closed_loop_at_theta_star_is_reference_model(k_p: float) -> None:
    """Closed loop of eq 14 evaluated pointwise in s (plant and filters as transfer functions)."""
    plant, m = one_mode(k_p=k_p), mrac()
    th = theta_star(plant, m)
    for s in POINTS:
        G = plant.transfer_function(s)
        lam = np.polyval(m.lambda_den, s)
        u_per_r = th[3] / (1 - th[0] / lam - G * (th[1] / lam + th[2]))
        wm = np.polyval(m.reference_num, s) / np.polyval(m.reference_den, s)
        assert abs(G * u_per_r - wm) <= TOL * abs(wm)


def test_error_model_transfer_functions() -> None:
    """C_c^T (sI-A_c)^-1 Bbar_c = W_m, B_1 gives W_m (s + p0); the printed B_c does not."""
    plant, m = one_mode(), mrac()
    em = error_model(plant, m)
    printed_err = 0.0
    for s in POINTS:
        wm = np.polyval(m.reference_num, s) / np.polyval(m.reference_den, s)
        assert abs(tf_at(em.A_c, em.Bbar_c, em.C_c, s) - wm) <= TOL * abs(wm)
        assert abs(tf_at(em.A_c, em.B_1, em.C_c, s) - wm * (s + m.p0)) <= TOL * abs(wm)
        rho_wm = wm * em.rho_star
        assert abs(tf_at(em.A_c, em.B_c, em.C_c, s) - rho_wm) <= TOL * abs(rho_wm)
        printed_err = max(printed_err, abs(tf_at(em.A_c, em.Bbar_c_printed, em.C_c, s) - wm))
    assert printed_err > 1e-3
    assert float((em.C_c.T @ em.Bbar_c)[0, 0]) == pytest.approx(0.0, abs=1e-14)
    assert em.rho_star * em.theta_star[-1] == pytest.approx(1.0, rel=1e-14)


def test_a_c_eigenvalues_are_lambda_z_lambda0_rm() -> None:
    """det(sI - A_c) = Lambda Z_p Lambda_0 R_m (here (s + 2)^2 (s^2 + s + 101))."""
    em = error_model(one_mode(), mrac())
    expected = np.polymul(np.polymul([1, 2.0], [1, 2.0]), [1, 1.0, 101.0])
    np.testing.assert_allclose(np.real(np.poly(em.A_c)), expected, rtol=1e-7, atol=1e-6)


def test_wrong_relative_degree() -> None:
    with pytest.raises(ParameterError, match="relative degree"):
        theta_star(one_mode(), mrac(reference_num=(1.0, 1.0)))


def test_wrong_lambda_degree() -> None:
    with pytest.raises(ParameterError, match="lambda_den must have degree"):
        theta_star(one_mode(), mrac(lambda_den=(1.0, 3.0, 2.0)))


def test_mismatched_dimensions() -> None:
    p = one_mode()
    bad = Plant(**{**p.__dict__, "B_u": np.ones((3, 1))})
    with pytest.raises(ParameterError, match="matching dimensions"):
        theta_star(bad, mrac())


def test_non_hurwitz_a_c() -> None:
    with pytest.raises(ParameterError, match="A_c must be Hurwitz"):
        error_model(one_mode(), mrac(lambda_den=(1.0, -2.0)))
    em = error_model(one_mode(), mrac(lambda_den=(1.0, -2.0)), require_hurwitz=False)
    assert np.max(np.linalg.eigvals(em.A_c).real) > 0
