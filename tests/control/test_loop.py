"""The closed loop: layout, gating, choices, fixed loop against python-control, ideal matching."""

from __future__ import annotations

import casadi as ca
import control
import numpy as np
import pytest

from workbench.control.loop import CONTROLLERS, build_closed_loop
from workbench.errors import ParameterError
from workbench.plant.model import Plant, modal_plant
from workbench.sim.simulate import rk4_simulator
from workbench.study.model import load_study, with_overrides

STUDY = load_study()


def hand_plant(b: float = 1.0, modes: int = 1) -> Plant:
    return modal_plant(
        name="design" if modes == 1 else "truth",
        omegas=np.array([9.0, 45.0, 130.0][:modes]),
        zetas=np.full(modes, 0.01),
        b_modal=np.array([b, 0.5 * b, 0.2 * b][:modes]),
        c_modal=np.array([2.0, -1.0, 0.5][:modes]),
        c_tip_modal=np.array([1.0, 0.3, 0.1][:modes]),
        output_label="y",
    )


def _eval(loop, x, d=0.0, r=0.0, on=1.0) -> list[np.ndarray]:
    return [np.array(v).ravel() for v in loop.rhs(x, d, r, on)]


def test_state_layout_and_initial_state() -> None:
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=hand_plant())
    assert loop.state_labels == (
        "eta_1", "eta_1_dot", "w1", "w2", "phi_1", "phi_2", "phi_3", "phi_4",
        "theta_1", "theta_2", "theta_3", "theta_4", "ym", "ym_dot",
    )  # fmt: skip
    assert loop.x0[loop.theta_slice()].tolist() == [-4.0, 2.0, -5.0, -2.0]
    assert loop.rhs.name_in() == ["x", "d", "r", "on"]
    assert loop.rhs.name_out() == ["xdot", "y", "u", "tip"]
    filt = with_overrides(STUDY, {"smc.derivative": "filtered"})
    assert build_closed_loop(filt, controller="mrac_smc", plant=hand_plant()).state_labels[-1] == (
        "z_e1"
    )
    truth = build_closed_loop(STUDY, controller="mrac", plant=hand_plant(modes=3))
    assert truth.n_states == 18 and truth.index("eta_3_dot") == 5


def test_gating_before_control_switches_on() -> None:
    rng = np.random.default_rng(1)
    for before in (True, False):
        study = with_overrides(STUDY, {"mrac.filters_before_on": before})
        loop = build_closed_loop(study, controller="mrac_smc", plant=hand_plant(), eta=2.0)
        x = rng.normal(size=loop.n_states)
        xdot, _, u, _ = _eval(loop, x, d=0.3, r=0.2, on=0.0)
        assert u == 0.0
        assert np.all(xdot[loop.theta_slice()] == 0)
        filters = xdot[loop.index("w1") : loop.index("phi_4") + 1]
        if before:  # w1 sees the applied u_p = 0, w2 and phi keep running
            assert xdot[loop.index("w1")] == pytest.approx(-2 * x[loop.index("w1")])
            assert np.all(filters[1:] != 0)
        else:
            assert np.all(filters == 0)


def test_filter_input_choice() -> None:
    rng = np.random.default_rng(2)
    a = build_closed_loop(STUDY, controller="mrac_smc", plant=hand_plant(), eta=2.0)
    b_study = with_overrides(STUDY, {"mrac.filter_input": "u"})
    b = build_closed_loop(b_study, controller="mrac_smc", plant=hand_plant(), eta=2.0)
    plain = build_closed_loop(STUDY, controller="mrac", plant=hand_plant())
    x = rng.normal(size=a.n_states)
    xa, _, ua, _ = _eval(a, x)
    xb, _, ub, _ = _eval(b, x)
    _, _, up, _ = _eval(plain, x)
    i = a.index("w1")
    assert ua == pytest.approx(ub)
    assert xa[i] == pytest.approx(-2 * x[i] + up[0])  # driven by u_p
    assert xb[i] == pytest.approx(-2 * x[i] + ub[0])  # driven by u = u_p + u_s


def test_fixed_loop_equals_python_control_interconnection() -> None:
    plant = hand_plant()
    loop = build_closed_loop(STUDY, controller="fixed", plant=plant)
    th = np.array(STUDY.mrac.theta0)
    w1 = control.tf2ss(control.tf([1.0], [1.0, 2.0]), inputs="u", outputs="w1", name="w1f")
    w2 = control.tf2ss(control.tf([1.0], [1.0, 2.0]), inputs="y", outputs="w2", name="w2f")
    law = control.ss([], [], [], [th], inputs=["w1", "w2", "y", "r"], outputs="u", name="law")
    cl = control.interconnect(
        [plant.to_statespace(), w1, w2, law], inplist=["d", "r"], outlist=["y", "tip"]
    )
    x, d = ca.SX.sym("x", loop.n_states), ca.SX.sym("d")
    xdot, _, _, tip = loop.rhs(x, d, 0.0, 1.0)
    jac = ca.Function(
        "j", [x, d], [ca.jacobian(xdot, x), ca.jacobian(xdot, d), ca.jacobian(tip, x)]
    )
    A, B, C = (np.array(v) for v in jac(loop.x0, 0.0))
    for w in (1.0, 9.0, 30.0, 200.0):
        mine = (C @ np.linalg.solve(1j * w * np.eye(len(A)) - A, B)).item()
        ref = cl(1j * w)[1, 0]
        assert mine == pytest.approx(ref, rel=1e-9)
    # time domain: a unit step in d for 2 s, RK4 at 1 ms against the exact discretisation
    n = 2000
    sim = rk4_simulator(loop, dt=1e-3, n_steps=n)
    ours = np.array(sim(loop.x0, np.ones((1, n)), 0.0, 1.0)[3]).ravel()
    t = np.arange(n + 1) * 1e-3
    resp = control.forced_response(cl, T=t, U=np.vstack([np.ones(n + 1), np.zeros(n + 1)]))
    ref_tip = resp.outputs[1][1:]
    assert np.max(np.abs(ours - ref_tip)) <= 1e-7 * np.max(np.abs(ref_tip))


def test_fixed_smc_is_fixed_plus_the_compensator() -> None:
    """fixed_smc = fixed theta(0) control plus -eta tanh(a s), s = C A x_p + lam C x_p - ..."""
    rng = np.random.default_rng(4)
    plant = hand_plant()
    fixed = build_closed_loop(STUDY, controller="fixed", plant=plant)
    smc = build_closed_loop(STUDY, controller="fixed_smc", plant=plant, eta=3.0)
    assert smc.state_labels == fixed.state_labels and np.array_equal(smc.x0, fixed.x0)
    assert smc.setup["controller"]["adaptive"] is False
    assert smc.setup["controller"]["smc"]["enabled"] is True and fixed.compensator is None
    A, Bu, C = plant.A, np.ravel(plant.B_u), np.ravel(plant.C)
    for _ in range(3):
        x = rng.normal(size=smc.n_states)
        d = float(rng.normal())
        xp, xm = x[:2], x[smc.index("ym") : smc.index("ym") + 2]
        e1 = C @ xp - xm[0]  # W_m = 1/(s^2 + s + 101): ym is the first reference state
        e1_dot = C @ A @ xp - xm[1]
        law = -3.0 * np.tanh(STUDY.smc.a * (e1_dot + STUDY.smc.lam * e1))
        xdot_f, _, u_f, _ = _eval(fixed, x, d=d)
        xdot_s, _, u_s, _ = _eval(smc, x, d=d)
        expected = xdot_f.copy()
        expected[:2] += Bu * law  # the filter w1 is driven by u_p only (filter_input = "u_p")
        assert np.allclose(xdot_s, expected, rtol=1e-12, atol=1e-12)
        assert u_s == pytest.approx(u_f + law, rel=1e-12)
        assert smc.compensator is not None
        comp = smc.compensator(x=x, d=d, r=0.0, on=1.0, v=law)
        assert np.allclose(np.ravel(comp["xdot"]), xdot_s, rtol=1e-12, atol=1e-12)
        assert float(comp["s"]) == pytest.approx(e1_dot + STUDY.smc.lam * e1, rel=1e-12)
    # the theta states never move
    assert np.all(_eval(smc, rng.normal(size=smc.n_states))[0][smc.theta_slice()] == 0)


def test_ideal_controller_makes_the_plant_track_the_reference_model() -> None:
    plant = hand_plant()
    loop = build_closed_loop(STUDY, controller="ideal", plant=plant)
    assert loop.setup["controller"]["theta0_source"] == "theta_star of the design plant"
    n = 3000
    sim = rk4_simulator(loop, dt=1e-3, n_steps=n)
    r = np.sin(np.arange(n) * 1e-3 * 3.0)[None, :] + 1.0
    xs, ys, _, _ = (np.array(v) for v in sim(loop.x0, 0.0, r, 1.0))
    ym = xs[loop.index("ym")]
    # the matching identity (eqs 14-21): y_p = W_m r exactly with zero initial conditions
    assert np.max(np.abs(ys.ravel() - ym)) <= 1e-6 * np.max(np.abs(ym))
    assert np.all(xs[loop.theta_slice()] == loop.x0[loop.theta_slice(), None])


def test_ideal_on_the_truth_plant_uses_the_design_theta_star() -> None:
    from workbench.control.matching import theta_star
    from workbench.plant.from_study import plant_for

    loop = build_closed_loop(STUDY, controller="ideal", plant=plant_for(STUDY, "truth"))
    expected = theta_star(plant_for(STUDY, "design"), STUDY.mrac)
    assert np.allclose(loop.x0[loop.theta_slice()], expected, rtol=1e-12)
    assert loop.setup["controller"]["theta0_source"] == "theta_star of the design plant"


def test_negative_kp_flips_the_adaptation() -> None:
    x = np.random.default_rng(3).normal(size=14)
    pos = build_closed_loop(STUDY, controller="mrac", plant=hand_plant(1.0))
    neg = build_closed_loop(STUDY, controller="mrac", plant=hand_plant(-1.0))
    assert neg.setup["controller"]["sign_kp"] == -1
    tp, tn = (_eval(lp, x)[0][lp.theta_slice()] for lp in (pos, neg))
    e1 = 2.0 * x[0] - x[12]  # y_p - y_m (C_p = [2, 0]) is the same for both plants
    phi = x[4:8]
    assert np.allclose(tp, -np.array(STUDY.mrac.gamma) * e1 * phi)
    assert np.allclose(tn, -tp)


def test_bad_loop_input_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="controller must be one of"):
        build_closed_loop(STUDY, controller="pid", plant=hand_plant())
    with pytest.raises(ParameterError, match="eta must be"):
        build_closed_loop(STUDY, controller="mrac_smc", plant=hand_plant(), eta=-1.0)
    p = hand_plant()
    with_d = Plant(**{**p.__dict__, "D": np.ones((1, 1))})
    with pytest.raises(ParameterError, match="plant.D must be 0"):
        build_closed_loop(STUDY, controller="mrac", plant=with_d)
    with_cb = Plant(**{**p.__dict__, "C": np.array([[1.0, 1.0]])})
    with pytest.raises(ParameterError, match="C_p B_p = 0"):
        build_closed_loop(STUDY, controller="mrac_smc", plant=with_cb)
    assert set(CONTROLLERS) == {"open_loop", "fixed", "fixed_smc", "mrac", "mrac_smc", "ideal"}


def test_eq36_as_printed_fails_for_negative_kp(monkeypatch: pytest.MonkeyPatch) -> None:
    """k_p < 0: e1 grows far faster under eq 36 (no sign) than under eqs 30-31 (plant's sign)."""
    plant = hand_plant(-0.75)  # k_p = 2 * -0.75 < 0
    n = 30000
    t = np.arange(n) * 1e-3
    r = (np.sin(2 * t) + np.sin(5.3 * t))[None]

    def growth() -> float:
        loop = build_closed_loop(STUDY, controller="mrac", plant=plant)
        xs, y, _, _ = (
            np.array(v) for v in rk4_simulator(loop, dt=1e-3, n_steps=n)(loop.x0, 0, r, 1)
        )
        e1 = y.ravel() - xs[loop.index("ym")]
        return float(np.sqrt(np.mean(e1[-5000:] ** 2)) / np.sqrt(np.mean(e1[:5000] ** 2)))

    as_in_eq30 = growth()
    monkeypatch.setattr("workbench.control.loop.sign_rho", lambda plant, mrac: 1)
    as_printed_eq36 = growth()
    # measured: 1.56 with eqs 30-31, 7.6 with eq 36 as printed
    assert as_in_eq30 < 2.0 and as_printed_eq36 > 3.0 * as_in_eq30
