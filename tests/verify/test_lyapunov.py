"""The closed loop and V of eq 25: error-model identities, V decrease, a second implementation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from workbench.control.matching import error_model
from workbench.plant.model import Plant, modal_plant
from workbench.study.model import load_study
from workbench.verify.lmi import kyp_lmi
from workbench.verify.lyapunov import initial_state, lyapunov_functions, trace
from workbench.verify.realisation import triple


def one_mode() -> Plant:
    return modal_plant(
        name="design",
        omegas=np.array([10.3]),
        zetas=np.array([0.01]),
        b_modal=np.array([0.7]),
        c_modal=np.array([1.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


@pytest.fixture(scope="module")
def setup() -> tuple:
    study = load_study()
    plant = one_mode()
    em = error_model(plant, study.mrac)
    P = kyp_lmi(triple(em.A_c, em.B_1, em.C_c), strict=False).P
    assert P is not None
    tr = trace(
        plant,
        em,
        gamma=np.asarray(study.mrac.gamma),
        P=P,
        theta0=np.asarray(study.mrac.theta0),
        y0=1.0,
        reference=(1.0, 1.0),
        duration=4.0,
        dt=1e-3,
    )
    return study, plant, em, P, tr


def test_error_model_identities_along_trajectory(setup: tuple) -> None:
    *_, tr = setup
    assert np.max(tr.ebar_residual) <= 1e-9  # eq 24 with the derived B_c
    assert np.max(tr.ebar_residual_printed) >= 1e-2  # eq 21's printed B_c does not satisfy it
    assert np.max(np.abs(tr.e1_residual)) <= 1e-9 * np.max(np.abs(tr.e1))
    assert np.max(np.abs(tr.up_residual)) <= 1e-9  # eq 30


def test_v_does_not_increase(setup: tuple) -> None:
    *_, tr = setup
    assert np.max(tr.Vdot / tr.Vdot_scale) <= 1e-8
    assert np.max(np.diff(tr.V)) <= 1e-9 * tr.V[0]
    # and dV/dt is -e_bar^T Q e_bar / 2 (eq 29)
    assert np.max(np.abs(tr.Vdot - tr.Vdot_model) / tr.Vdot_scale) <= 1e-8


def test_v_integral_matches_samples(setup: tuple) -> None:
    """V(T) - V(0) against the trapezoidal integral of dV/dt (independent of the sampling)."""
    *_, tr = setup
    integral = np.trapezoid(tr.Vdot, tr.t)
    assert tr.V[-1] - tr.V[0] == pytest.approx(integral, rel=2e-3)


def test_same_trajectory_as_the_workbench_closed_loop(setup: tuple) -> None:
    """y_p and theta of the error-system loop against workbench.control.loop's 'mrac' loop."""
    from workbench.control.loop import build_closed_loop

    study, plant, em, P, _ = setup
    loop = build_closed_loop(study, controller="mrac", plant=plant)
    labels = loop.state_labels
    step, _, nx = lyapunov_functions(plant, em, np.asarray(study.mrac.gamma), P)
    x_mine = initial_state(plant, em, np.asarray(study.mrac.theta0), 1.0)
    x_loop = np.zeros(loop.n_states)
    x_loop[: plant.n_states] = x_mine[: plant.n_states]
    for i in range(4):
        x_loop[labels.index(f"theta_{i + 1}")] = study.mrac.theta0[i]
    xs, rs = ca.SX.sym("x", loop.n_states), ca.SX.sym("r")
    f = ca.Function("f", [xs, rs], [loop.rhs(xs, 0.0, rs, 1.0)[0]])
    h = 1e-3
    for _ in range(2000):  # 2 s, r = 0, RK4 on both
        k1 = f(x_loop, 0)
        k2 = f(x_loop + h / 2 * k1, 0)
        k3 = f(x_loop + h / 2 * k2, 0)
        k4 = f(x_loop + h * k3, 0)
        x_loop = np.asarray(x_loop + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)).ravel()
        x_mine = np.asarray(step(x_mine, 0.0, 0.0, h)).ravel()
    th_theirs = [x_loop[labels.index(f"theta_{i + 1}")] for i in range(4)]
    n = plant.n_states
    theta_mine = x_mine[n + 2 + 4 : n + 2 + 8]
    np.testing.assert_allclose(theta_mine, th_theirs, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(x_mine[:n], x_loop[:n], rtol=1e-8, atol=1e-12)
