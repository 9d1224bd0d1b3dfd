"""Simulators against scipy solve_ivp on independently written equations; batches; divergence."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.commands.cli import main
from workbench.commands.simulate import command
from workbench.control.loop import build_closed_loop
from workbench.errors import DivergenceError, ParameterError
from workbench.plant.model import Plant, modal_plant
from workbench.results.record import Result
from workbench.sim import integrators
from workbench.sim.integrators import evaluate, rk4_summary_lanes, rk4_summary_simulator
from workbench.sim.jit import compile as jitmod
from workbench.sim.jit import lanes as jit_lanes
from workbench.sim.monte_carlo import monte_carlo
from workbench.sim.simulate import (
    cvodes_simulator,
    find_divergence,
    rk4_simulator,
    simulate_batch,
    simulate_scenario,
)
from workbench.study.model import load_study, with_overrides

STUDY = load_study()


def one_mode(omega: float, zeta: float, b: float, c: float) -> Plant:
    """A one-mode design plant b c / (s^2 + 2 zeta omega s + omega^2), tip = eta_1."""
    return modal_plant(
        name="design",
        omegas=np.array([omega]),
        zetas=np.array([zeta]),
        b_modal=np.array([b]),
        c_modal=np.array([c]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


PLANT = one_mode(9.0, 0.01, 1.5, 0.8)
DT, N, HOLD = 1e-3, 3000, 100  # 3 s; inputs change every 0.1 s (HOLD steps)


def paper_rhs(
    t: float, x: np.ndarray, d: float, r: float, on: float, eta: float, tau: float | None
):
    """Eqs 11, 13, 32-36 typed from the paper (n = 2, one mode), independent of workbench."""
    A, B, C = PLANT.A, PLANT.B_u.ravel(), PLANT.C.ravel()
    xp, w1, w2, phi, th, ym, ymd = x[:2], x[2], x[3], x[4:8], x[8:12], x[12], x[13]
    G = np.array([18.0, 10.0, 10.0, 10.0])
    yp = C @ xp
    e1 = yp - ym
    w = np.array([w1, w2, yp, r])
    up = th @ w - phi @ (G * phi) * e1  # sgn(rho*) = +1 for this plant
    e1d = C @ (A @ xp) - ymd if tau is None else (e1 - x[14]) / tau
    us = -eta * np.tanh(0.5 * (e1d + 4.0 * e1))
    u = on * (up + us)
    dx = np.concatenate(
        [
            A @ xp + B * (u + d),
            [-2 * w1 + on * up, -2 * w2 + yp],
            -phi + w,
            -on * G * e1 * phi,
            [ymd, -101 * ym - ymd + r],
            [] if tau is None else [(e1 - x[14]) / tau],
        ]
    )
    return dx


def _inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    d = np.repeat(rng.normal(size=N // HOLD) * 2.0, HOLD)
    r = np.repeat(0.5 * np.sin(np.arange(N // HOLD)), HOLD)
    on = (np.arange(N) >= 500).astype(float)
    return d, r, on


def _reference(x0: np.ndarray, eta: float, tau: float | None) -> np.ndarray:
    d, r, on = _inputs()
    states, x = [], x0.copy()
    for k in range(0, N, HOLD):  # one solve_ivp per constant-input segment
        sol = solve_ivp(
            paper_rhs,
            (k * DT, (k + HOLD) * DT),
            x,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            t_eval=(k + 1 + np.arange(HOLD)) * DT,
            args=(d[k], r[k], on[k], eta, tau),
        )
        states.append(sol.y)
        x = sol.y[:, -1]
    return np.hstack(states)


@pytest.mark.parametrize("derivative", ["ideal", "filtered"])
def test_rk4_and_cvodes_match_solve_ivp_on_the_papers_equations(derivative: str) -> None:
    study = with_overrides(STUDY, {"smc.derivative": derivative})
    loop = build_closed_loop(study, controller="mrac_smc", plant=PLANT, eta=2.0)
    x0 = loop.x0 + np.r_[1e-2, -0.05, np.zeros(loop.n_states - 2)]
    tau = None if derivative == "ideal" else study.smc.derivative_tau
    ref = _reference(x0, 2.0, tau)
    d, r, on = _inputs()
    rk4 = np.array(rk4_simulator(loop, dt=DT, n_steps=N)(x0, d[None], r[None], on[None])[0])
    cv = np.array(cvodes_simulator(loop, dt=DT, n_steps=N)(x0, d[None], r[None], on[None])[0])
    scale = np.max(np.abs(ref), axis=1, keepdims=True) + 1e-300
    # RK4 at h = 1 ms (local error O(h^5)) lands 1e-9 of each state's range from DOP853 with
    # the ideal derivative, 2.4e-8 with the 10 ms filter (|lambda h| = 0.1); CVODES at rtol
    # 1e-12 about 1e-9 in both: allow 1e-8 (RK4 filtered: 1e-7)
    rk4_tol = 1e-8 if derivative == "ideal" else 1e-7
    assert np.max(np.abs(rk4 - ref) / scale) < rk4_tol
    assert np.max(np.abs(cv - ref) / scale) < 1e-8


def test_batch_equals_a_loop_of_single_runs() -> None:
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    rng = np.random.default_rng(0)
    n = 500
    ds = rng.normal(size=(5, n))
    x0 = np.tile(loop.x0, (5, 1))
    x0[:, loop.theta_slice()] += rng.normal(size=(5, 4)) * 0.1  # parameter sets via theta(0)
    batch = simulate_batch(loop, dt=DT, d=ds, r=0.0, on=1.0, x0=x0, chunk=2)
    sim = rk4_simulator(loop, dt=DT, n_steps=n)
    for i in range(5):
        xs, y, u, tip = (np.array(v) for v in sim(x0[i], ds[i][None], 0.0, 1.0))
        assert np.allclose(batch.tip[i], tip.ravel(), rtol=1e-13, atol=0)
        assert np.allclose(batch.u[i], u.ravel(), rtol=1e-13, atol=1e-300)
        assert np.allclose(batch.x_final[i], xs[:, -1], rtol=1e-13, atol=0)
    assert batch.finite.all()
    with pytest.raises(ParameterError, match="x0 must have shape"):
        simulate_batch(loop, dt=DT, d=ds, x0=x0[:2])


def test_divergence_is_flagged_with_time_and_state() -> None:
    zeta = -0.05  # an unstable plant: envelope exp(0.05 * 9 t)
    unstable = one_mode(9.0, zeta, 1.0, 1.0)
    study = with_overrides(STUDY, {"simulation.divergence_threshold": 1e3})
    tr = simulate_scenario(study, "fig2", "open_loop", plant=unstable, jit=False)
    dv = tr.divergence
    assert dv is not None and dv["state"] in ("eta_1", "eta_1_dot")
    assert abs(dv["value"]) > 1e3
    k = int(np.flatnonzero(tr.t == dv["time_s"])[0])
    assert np.all(np.abs(tr.x[:k]) <= 1e3)  # it is the first crossing
    # the envelope of eta_1_dot reaches 1e3 when A w exp(0.45 t) ~ 1e3: within a few periods
    t_env = np.log(1e3) / (-zeta * 9.0)
    assert t_env - 5.0 < dv["time_s"] < t_env + 10.0
    with pytest.raises(DivergenceError, match=r"diverged at t = .* \(state eta_1"):
        tr.raise_if_diverged()
    x = np.array([[0.0, 1.0], [np.nan, 0.0]])
    assert find_divergence(x, np.array([0.0, 0.1]), ("a", "b"), 10.0) == {
        "time_s": 0.1,
        "state": "a",
        "value": pytest.approx(np.nan, nan_ok=True),
    }


def test_cvodes_returns_nan_after_a_divergence_instead_of_failing() -> None:
    # x'' = 9 x' - 81 x + d: envelope exp(4.5 t), d = 1 held; past |x_i| = 1e3 the steps
    # return NaN, including those after the first NaN state (whose norm_inf is 0, not NaN)
    loop = build_closed_loop(STUDY, controller="open_loop", plant=one_mode(9.0, -0.5, 1.0, 1.0))
    n = 4000
    sim = cvodes_simulator(loop, dt=DT, n_steps=n, divergence_threshold=1e3)
    x = np.array(sim(loop.x0, np.ones((1, n)), 0.0, 1.0)[0]).T
    t = (np.arange(n) + 1) * DT
    dv = find_divergence(x, t, loop.state_labels, 1e3)
    assert dv is not None and dv["state"] in ("eta_1", "eta_1_dot")
    k = int(np.flatnonzero(t == dv["time_s"])[0])
    assert np.all(np.isfinite(x[:k])) and np.all(np.abs(x[:k]) <= 1e3)
    assert np.all(np.isnan(x[k + 1 :]))
    rk4 = np.array(rk4_simulator(loop, dt=DT, n_steps=k)(loop.x0, np.ones((1, k)), 0.0, 1.0)[0])
    scale = np.max(np.abs(x[:k]), axis=0) + 1e-300
    assert np.max(np.abs(x[:k] - rk4.T) / scale) < 2e-8  # RK4 at 1 ms over 2.1 s: 3.9e-9


def test_evaluate_gives_the_bits_of_a_plain_call(monkeypatch: pytest.MonkeyPatch) -> None:
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    d, r, on = _inputs()
    sim = rk4_simulator(loop, dt=DT, n_steps=N)
    for args in ((loop.x0, d[None], r[None], on[None]), (loop.x0[None], d[None], 0.0, 1.0)):
        plain = [np.array(v) for v in sim(*args)]
        fast = evaluate(sim, *args)
        assert [a.shape for a in fast] == [a.shape for a in plain]
        assert all(np.array_equal(a, b) for a, b in zip(fast, plain, strict=True))
    # matrices are read and written column by column, as CasADi stores them
    a, b = ca.MX.sym("a", 3, 2), ca.MX.sym("b", 2, 4)
    f = ca.Function("f", [a, b], [a @ b, ca.sin(a).T])
    A, B = np.arange(6.0).reshape(3, 2), np.arange(8.0).reshape(2, 4) - 3
    out = evaluate(f, A, B)
    assert np.array_equal(out[0], A @ B) and np.array_equal(out[1], np.array(f(A, B)[1]))
    # a sparse output and a mismatched argument take CasADi's own path
    g = ca.Function("g", [a], [ca.diag(ca.vec(a)[:2])])
    assert np.array_equal(evaluate(g, A)[0], np.diag([0.0, 2.0]))
    with pytest.raises(RuntimeError, match="dimension mismatch|mismatching"):
        evaluate(f, A, np.ones(3))
    # a failing CVODES step still raises, naming its flag
    monkeypatch.setattr(integrators, "cvodes_step_limit", lambda dt, rtol, atol: 3)
    cv = cvodes_simulator(loop, dt=DT, n_steps=20)
    with pytest.raises(RuntimeError, match="CV_TOO_MUCH_WORK"):
        evaluate(cv, loop.x0, d[None, :20], r[None, :20], on[None, :20])


def test_jit_matches_the_virtual_machine_and_caches_outside_the_cwd(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache, cwd = tmp_path / "cache", tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.setenv("WORKBENCH_CACHE", str(cache))
    monkeypatch.chdir(cwd)
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    d = np.sin(np.arange(300) * 0.01)[None]
    vm = np.array(rk4_simulator(loop, dt=DT, n_steps=300)(loop.x0, d, 0.0, 1.0)[3])
    fast = rk4_simulator(loop, dt=DT, n_steps=300, jit=True)
    if jitmod.compiler() is not None:
        assert jitmod.last_status() == "compiled"
        assert len(list((cache / "jit").glob("*.so"))) == 1
        rk4_simulator(loop, dt=DT, n_steps=300, jit=True)
        assert jitmod.last_status() == "cached"
    assert np.allclose(np.array(fast(loop.x0, d, 0.0, 1.0)[3]), vm, rtol=1e-12, atol=1e-300)
    assert os.listdir(cwd) == []
    # gradients through the compiled function equal the virtual machine's
    ds = ca.MX.sym("d", 1, 300)
    for f in (fast, rk4_simulator(loop, dt=DT, n_steps=300)):
        g = ca.Function("g", [ds], [ca.gradient(ca.sumsqr(f(loop.x0, ds, 0.0, 1.0)[3]), ds)])
        grad = np.array(g(d))
        if f is fast:
            fast_grad = grad
    assert np.allclose(fast_grad, grad, rtol=1e-10, atol=1e-300)
    # no compiler: a clean fallback with the same answer
    monkeypatch.setattr(jitmod, "compiler", lambda: None)
    slow = rk4_simulator(loop, dt=DT, n_steps=300, jit=True)
    assert jitmod.last_status().startswith("fallback")
    assert np.allclose(np.array(slow(loop.x0, d, 0.0, 1.0)[3]), vm, rtol=0, atol=0)


def test_summary_simulator_compiled_and_in_the_vm_equals_the_full_trajectory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache, cwd = tmp_path / "cache", tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.setenv("WORKBENCH_CACHE", str(cache))
    monkeypatch.chdir(cwd)
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    d, r, on = _inputs()
    after = (np.arange(N) >= 1200).astype(float)
    xs, _, u, tip = (np.array(v) for v in rk4_simulator(loop, dt=DT, n_steps=N)(loop.x0, d, r, on))
    tip, u = tip.ravel(), u.ravel()
    expected = [
        np.sum(tip**2),
        np.sum(after * tip**2),
        np.max(np.abs(tip)),
        np.sum(u**2),
        np.max(np.abs(u)),
    ]
    vm = rk4_summary_simulator(loop, dt=DT, n_steps=N)
    fast = rk4_summary_simulator(loop, dt=DT, n_steps=N, jit=True)
    if jitmod.compiler() is not None:
        assert jitmod.last_status() == "compiled"
        assert fast.name() == vm.name() and fast.name_in() == vm.name_in()
    results = []
    for f in (vm, fast):
        xf, acc = (np.array(v).ravel() for v in f(loop.x0, d, r, on, after[None]))
        assert np.allclose(xf, xs[:, -1], rtol=1e-12, atol=0)
        assert np.allclose(acc, expected, rtol=1e-12, atol=0)
        results.append(np.concatenate([xf, acc]))
    # the same operations in C and in the VM: the same numbers
    assert np.array_equal(results[0], results[1])
    assert os.listdir(cwd) == []
    monkeypatch.setattr(jitmod, "compiler", lambda: None)
    slow = rk4_summary_simulator(loop, dt=DT, n_steps=N, jit=True)
    assert jitmod.last_status().startswith("fallback")
    assert np.array_equal(
        np.array(slow(loop.x0, d, r, on, after[None])[1]).ravel(), results[0][-5:]
    )


def test_lockstep_summary_gives_each_run_the_numbers_of_a_single_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    n, lanes = 800, 4
    rng = np.random.default_rng(3)
    d = rng.normal(size=(lanes, n))
    r = np.tile(0.2 * np.sin(np.arange(n) * 0.01), (lanes, 1))
    on = np.tile((np.arange(n) >= 100).astype(float), (lanes, 1))
    after = np.tile((np.arange(n) >= 300).astype(float), (lanes, 1))
    x0 = np.tile(loop.x0, (lanes, 1))
    x0[:, loop.theta_slice()] += rng.normal(size=(lanes, 4)) * 0.1
    batch = rk4_summary_lanes(loop, dt=DT, n_steps=n, lanes=lanes)
    if jitmod.compiler() is None:
        assert batch is None
        return
    assert batch is not None
    xf, acc = (np.array(v) for v in batch(x0.T, d.T, r.T, on.T, after.T))
    assert xf.shape == (loop.n_states, lanes) and acc.shape == (5, lanes)
    single = rk4_summary_simulator(loop, dt=DT, n_steps=n)
    for q in range(lanes):
        args = (x0[q], d[q][None], r[q][None], on[q][None], after[q][None])
        xq, aq = (np.array(v).ravel() for v in single(*args))
        assert np.array_equal(xf[:, q], xq) and np.array_equal(acc[:, q], aq)
    assert [p.name for p in tmp_path.iterdir()] == ["cache"]
    # an operation the lane emitter does not know: no lockstep version (the caller falls back)
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    init = ca.Function("t_init", [ca.SX.sym("x", 2), p], [ca.SX.zeros(2)])
    step = ca.Function("t_step", [z, p, ca.SX.sym("pn", 1)], [ca.atan(z) + p])
    final = ca.Function("t_final", [z], [z])
    assert jit_lanes.compiled_scan_lanes("t", init, step, final, 5, 2, ["x0", "p"], ["z"]) is None


def test_gradient_through_rk4_matches_finite_differences() -> None:
    loop = build_closed_loop(STUDY, controller="mrac_smc", plant=PLANT, eta=2.0)
    n = 200
    sim = rk4_simulator(loop, dt=DT, n_steps=n)
    ds = ca.MX.sym("d", 1, n)
    cost = ca.sumsqr(sim(loop.x0, ds, 0.0, 1.0)[3])
    f = ca.Function("f", [ds], [cost, ca.gradient(cost, ds)])
    d0 = np.cos(np.arange(n) * 0.05)[None]
    _, grad = (np.array(v) for v in f(d0))
    for k in (0, 57, 150):
        h = 1e-6
        e = np.zeros_like(d0)
        e[0, k] = h
        fd = (float(f(d0 + e)[0]) - float(f(d0 - e)[0])) / (2 * h)
        assert grad.ravel()[k] == pytest.approx(fd, rel=1e-5)


def test_bad_simulation_input_is_a_parameter_error() -> None:
    loop = build_closed_loop(STUDY, controller="mrac", plant=PLANT)
    with pytest.raises(ParameterError, match="dt must be a finite number > 0"):
        rk4_simulator(loop, dt=-1e-3, n_steps=10)
    with pytest.raises(ParameterError, match="n_steps must be an integer >= 1"):
        rk4_simulator(loop, dt=1e-3, n_steps=0)
    with pytest.raises(ParameterError, match="scenario must be one of"):
        simulate_scenario(STUDY, "fig7", "mrac", plant=PLANT)
    with pytest.raises(ParameterError, match="controller must be one of"):
        simulate_scenario(STUDY, "fig2", "lqr", plant=PLANT)
    coarse = with_overrides(STUDY, {"simulation.dt": 0.01, "simulation.output_dt": 0.01})
    fast = one_mode(300.0, 0.01, 1.0, 1.0)
    with pytest.raises(ParameterError, match=r"simulation.dt must be < 0.0083\d* s for RK4"):
        simulate_scenario(coarse, "fig2", "open_loop", plant=fast, jit=False)
    with pytest.raises(ParameterError, match="method must be one of"):
        simulate_scenario(STUDY, "fig2", "mrac", plant=PLANT, method="euler")


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("scenarios.fig2.duration", -1.0, "scenarios.fig2.duration must be a number > 0"),
        ("simulation.dt", 0.0, "simulation.dt must be a number > 0"),
        ("simulation.output_dt", 1.5e-3, "simulation.output_dt must be a multiple"),
        ("scenarios.fig3.noise.sample_time", 0.007, "noise.sample_time must divide"),
        ("scenarios.fig2.duration", 40.0005, "duration must be a multiple"),
        ("mrac.reference_den", [1.0, -1.0, 101.0], "mrac.reference_den must be Hurwitz"),
        ("mrac.reference_den", [2.0, 1.0, 101.0], "mrac.reference_den must be monic"),
        ("mrac.lambda_den", [1.0, -2.0], "mrac.lambda_den must be Hurwitz"),
        ("mrac.theta0", [-4.0, 2.0, -5.0], "mrac.theta0 must have 2n = 4 entries"),
        ("mrac.gamma", [18.0, 10.0, 10.0], "mrac.gamma must have 2n = 4 positive entries"),
        ("smc.eta", -1.0, "smc.eta must be a number >= 0"),
    ],
)
def test_bad_study_values_are_rejected(path: str, value: object, message: str) -> None:
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        with_overrides(STUDY, {path: value})


def test_cli_errors_exit_with_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--scenario", "fig9", "--json"]) == 2
    err = capsys.readouterr().err
    assert "scenario must be one of" in err and len(err.strip().splitlines()) == 1


def test_simulate_command_saves_result_and_figure(tmp_path: Path) -> None:
    study = with_overrides(
        STUDY,
        {"simulation.jit": False, "scenarios.fig3.duration": 6.0, "scenarios.fig3.control_on": 1.0},
    )
    result = command(study=study, scenario="fig3", out=tmp_path / "r")
    data = result.data
    assert set(data["controllers"]) == {
        "open_loop",
        "fixed",
        "fixed_smc",
        "mrac",
        "mrac_smc",
        "ideal",
    }
    for m in data["controllers"].values():
        assert {"rms", "peak", "rms_after_on", "control_rms"} <= set(m)
    assert data["controllers"]["open_loop"]["control_rms"] == 0.0
    ctrl = data["setup"]["controller"]
    assert ctrl["control_on_s"] == 1.0 and ctrl["smc"]["eta"] == 2.0
    assert ctrl["filter_input"] == "u_p" and ctrl["filters_before_on"] is True
    assert ctrl["reference_input"]["kind"] == "zero" and ctrl["smc"]["derivative"] == "ideal"
    assert {"A", "B_u", "B_d", "C", "D"} <= set(data["setup"]["plant"])
    assert set(data["verdict"]) == {"design", "truth"}
    assert data["verdict"]["design"]["verdict"] in ("holds", "fails", "inconclusive")
    back = Result.load(tmp_path / "r")
    for key in ("t", "d", "r", "y_mrac", "u_mrac_smc", "theta_mrac", "truth_tip_fixed"):
        assert key in back.arrays
    tip = back.arrays["tip_open_loop"]
    m = data["controllers"]["open_loop"]
    assert m["rms"] == pytest.approx(float(np.sqrt(np.mean(tip**2))), rel=1e-12)
    assert m["peak"] == pytest.approx(float(np.max(np.abs(tip))), rel=1e-12)
    assert (tmp_path / "r" / "figures" / "fig3.png").stat().st_size > 1000
    assert (tmp_path / "r" / "figures" / "fig3.svg").read_text().startswith("<?xml")
    json.dumps(result.document(), allow_nan=False)


@pytest.mark.parametrize("jit", [False, True])
def test_monte_carlo_metrics_equal_single_runs(
    jit: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from workbench.sim.scenario import metrics

    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "cache"))
    study = with_overrides(
        STUDY, {"scenarios.fig3.duration": 2.0, "scenarios.fig3.control_on": 0.5}
    )
    seeds = [4, 9, 13]
    out = monte_carlo(study, "fig3", "mrac_smc", seeds, plant=PLANT, jit=jit, chunk=2)
    assert out["finite"].all()
    for i, s in enumerate(seeds):
        single = metrics(
            simulate_scenario(study, "fig3", "mrac_smc", plant=PLANT, seed=s, jit=False)
        )
        for key in ("rms", "rms_after_on", "peak", "control_rms"):
            assert out[key][i] == pytest.approx(single[key], rel=1e-12)
    with pytest.raises(ParameterError, match="no noise"):
        monte_carlo(study, "fig2", "mrac", [1], plant=PLANT, jit=False)


def test_verdict_rules() -> None:
    from workbench.sim.scenario import verdict

    def m(rms: float, diverged: bool = False) -> dict[str, object]:
        return {
            "rms_after_on": rms,
            "peak_after_on": 2 * rms,
            "control_rms": 1.0,
            "diverged": diverged,
        }

    assert verdict({"mrac": m(1.0), "mrac_smc": m(0.5)})["verdict"] == "holds"
    assert verdict({"mrac": m(1.0), "mrac_smc": m(1.5)})["verdict"] == "fails"
    assert verdict({"mrac": m(1.0), "mrac_smc": m(0.995)})["verdict"] == "inconclusive"
    assert verdict({"mrac": m(1.0, True), "mrac_smc": m(1.0)})["verdict"] == "holds"
    assert verdict({"mrac": m(1.0), "mrac_smc": m(1.0, True)})["verdict"] == "fails"
    assert verdict({"mrac": m(1.0, True), "mrac_smc": m(1.0, True)})["verdict"] == "inconclusive"
    assert verdict({"mrac": m(1.0)})["verdict"] == "inconclusive"
    full = verdict({"fixed": m(2.0), "mrac": m(1.0), "mrac_smc": m(0.5)})
    assert full["ratio_mrac_to_fixed"] == 0.5 and full["ratio_mrac_smc_to_mrac"] == 0.5


def test_midpoint_hold_of_a_sine_is_second_order_accurate() -> None:
    """Held inputs sampled at step midpoints vs the continuous sine (solve_ivp on A, B)."""
    loop = build_closed_loop(STUDY, controller="open_loop", plant=PLANT)
    w, n = 9.0, 5000
    A, B = PLANT.A, PLANT.B_u.ravel()

    def forced(t: float, x: np.ndarray) -> np.ndarray:
        return A @ x + B * np.sin(w * t)

    errors = []
    for h in (2e-3, 1e-3):
        steps = int(round(n * 1e-3 / h))
        d = np.sin(w * (np.arange(steps) + 0.5) * h)[None]
        tip = np.array(rk4_simulator(loop, dt=h, n_steps=steps)(loop.x0, d, 0.0, 0.0)[3]).ravel()
        t = (np.arange(steps) + 1) * h
        opts = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-14, "t_eval": t}
        sol = solve_ivp(forced, (0, t[-1]), np.zeros(2), **opts)
        ref = PLANT.C_tip.ravel() @ sol.y
        errors.append(np.max(np.abs(tip - ref)) / np.max(np.abs(ref)))
    # (w h)^2 / 24 = 3.4e-6 at h = 1 ms; halving h quarters the error
    assert errors[1] < 1e-5
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.1)


def test_find_divergence_agrees_with_an_elementwise_scan() -> None:
    """The one-pass check for the common case against a plain loop over every element."""
    rng = np.random.default_rng(7)
    labels = tuple(f"s{i}" for i in range(4))
    t = np.arange(30) * 0.1
    for trial in range(200):
        x = rng.standard_normal((30, 4)) * 3
        for _ in range(trial % 4):  # none, or a few bad entries: NaN, +-inf, beyond 8
            x[rng.integers(30), rng.integers(4)] = rng.choice([np.nan, np.inf, -np.inf, -9.0])
        expected = None
        for k in range(30):
            for i in range(4):
                v = x[k, i]
                if not math.isfinite(v) or abs(v) > 8.0:
                    expected = {"time_s": float(t[k]), "state": labels[i], "value": float(v)}
                    break
            if expected is not None:
                break
        got = find_divergence(x, t, labels, 8.0)
        if expected is None or got is None:
            assert got == expected
        else:
            assert (got["time_s"], got["state"]) == (expected["time_s"], expected["state"])
            assert got["value"] == expected["value"] or (
                math.isnan(got["value"]) and math.isnan(expected["value"])
            )
    inf_x = np.array([[1.0, np.inf]])  # an infinite threshold still flags infinite states
    assert find_divergence(inf_x, np.array([0.0]), ("a", "b"), np.inf) == {
        "time_s": 0.0,
        "state": "b",
        "value": np.inf,
    }
