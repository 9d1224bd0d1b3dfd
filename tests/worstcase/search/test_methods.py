"""Every method on the same problem: at or below the analytic bound; OCP within 0.1 % of it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from workbench.errors import ParameterError
from workbench.sim.jit import compile as jit
from workbench.study.model import with_overrides
from workbench.worstcase.grid import NONLINEAR_GRID, NONLINEAR_PHASE_PER_CELL
from workbench.worstcase.linear import bounds
from workbench.worstcase.problem import WorstCaseProblem, build_problem, validate
from workbench.worstcase.search.global_search import (
    FAMILIES,
    family_signal,
    global_search,
    random_search,
)
from workbench.worstcase.search.ocp import solve_ocp

CASE = (6.0, 0.05, 2.0, 0.5, 1.0)
HORIZON = 3.0


@pytest.fixture(scope="module")
def linear(small_study: Any, fake: Any) -> tuple[Any, Any]:
    study = with_overrides(small_study, {"worstcase.horizon": HORIZON})
    loop = fake.loop(*CASE)
    exact = fake.l1(*CASE, T=HORIZON)
    return study, loop, exact


def _problem(linear: Any, fake: Any, objective: str = "peak", **kw: Any) -> WorstCaseProblem:
    study, loop, _ = linear
    return build_problem(
        study, controller="fixed", objective=objective, loop=loop, simulator=fake.rk4, **kw
    )


def test_ocp_reaches_l1_bound(linear: Any, fake: Any) -> None:
    exact = linear[2]
    out = solve_ocp(_problem(linear, fake), budget=60, starts=2)
    lin = bounds.linearise(linear[1])
    assert lin is not None
    on_grid, sign = bounds.l1_grid(lin, horizon=HORIZON, grid=0.01)
    assert out.best_value <= exact * (1 + 1e-6)
    assert out.best_value >= 0.999 * exact
    assert out.best_value == pytest.approx(on_grid, rel=1e-6)  # the grid optimum itself
    # a verified linear loop: the box optimum dbar sign(g) from the exact cell coefficients,
    # simulated once, no gradient
    assert out.details["solver"] == "exact_linear"
    assert out.gradients == 0 and out.simulations == 1
    assert np.array_equal(out.best_d, np.where(sign != 0, sign, 1.0))
    # a second method: the sign-of-gradient ascent (adjoint sweeps of the integrator) reaches
    # the same vertex in one step and confirms it with a second gradient
    ascent = solve_ocp(_problem(linear, fake), budget=60, starts=2, solver="sign")
    assert ascent.details["solver"] == "sign" and ascent.gradients == 2
    assert np.mean(np.sign(ascent.best_d) == sign) > 0.98  # bang-bang, sign of h(T - t)
    assert ascent.best_value == pytest.approx(out.best_value, rel=1e-9)
    ipopt = solve_ocp(_problem(linear, fake), budget=60, starts=1, solver="ipopt")
    assert ipopt.details["solver"] == "ipopt"
    assert ipopt.best_value == pytest.approx(on_grid, rel=1e-6)


@pytest.mark.parametrize("method", ["global", "random"])
def test_search_methods_stay_below_bound(linear: Any, fake: Any, method: str) -> None:
    exact = linear[2]
    problem = _problem(linear, fake)
    run = global_search if method == "global" else random_search
    out = run(problem, budget=40, seed=1)
    assert out.simulations == 40
    assert 0.2 * exact < out.best_value <= exact * (1 + 1e-6)
    assert problem.feasible(out.best_d)


def test_dbar_scales_the_worst_case(linear: Any, fake: Any) -> None:
    out = solve_ocp(_problem(linear, fake, dbar=0.25), budget=30, starts=1)
    assert out.best_value == pytest.approx(0.25 * linear[2], rel=2e-3)
    assert np.max(np.abs(out.best_d)) <= 0.25 * (1 + 1e-9)


def test_energy_objective_below_hinf_bound(linear: Any, fake: Any) -> None:
    problem = _problem(linear, fake, "energy")
    lin = bounds.linearise(linear[1])
    assert lin is not None
    hinf, _ = bounds.hinf_norm(lin)
    out = solve_ocp(problem, budget=20, starts=1)
    assert 0 < out.best_value <= hinf**2 * HORIZON * (1 + 1e-6)
    # the sign ascent only climbs: better than the resonant sine it started from
    assert out.best_value >= out.history[0]


def test_rate_bound_is_respected(linear: Any, fake: Any) -> None:
    study, loop, exact = linear
    limited = with_overrides(study, {"worstcase.rate_bound": 20.0})
    problem = build_problem(
        limited, controller="fixed", objective="final", loop=loop, simulator=fake.rk4
    )
    out = solve_ocp(problem, budget=40, starts=1)
    assert problem.feasible(out.best_d, tol=1e-6)
    assert out.best_value < exact  # cannot switch instantly any more


def test_adaptive_loop_sign_ascent_and_drift(linear: Any, fake: Any) -> None:
    study, _, _ = linear
    loop = fake.loop(*CASE, adaptive=True)
    problem = build_problem(
        study, controller="mrac", objective="drift", loop=loop, simulator=fake.rk4
    )
    out = solve_ocp(problem, budget=15, starts=1)
    assert out.details["solver"] == "sign"
    traj = problem.simulate(out.best_d)
    # independent: theta(T) - theta(0) = int y^2 dt, rectangle rule on the output grid
    drift = float(np.sum(traj.y**2) * problem.dt)
    assert out.best_value == pytest.approx(drift, rel=2e-3)
    assert out.simulations <= 15


def test_family_signals_are_feasible(linear: Any, fake: Any) -> None:
    problem = _problem(linear, fake)
    rng = np.random.default_rng(0)
    for family in FAMILIES:
        dim = {"sinusoid": 2, "square": 2, "chirp": 3, "multisine": 9, "bangbang": 13}[family]
        d = family_signal(problem, family, rng.uniform(size=dim))
        assert d.shape == (problem.n_cells,) and problem.feasible(d)


def test_interrupt_keeps_best_so_far(linear: Any, fake: Any, monkeypatch: Any) -> None:
    problem = _problem(linear, fake)
    calls = {"n": 0}
    original = WorstCaseProblem.simulate

    def flaky(self: WorstCaseProblem, d: np.ndarray) -> Any:
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return original(self, d)

    monkeypatch.setattr(WorstCaseProblem, "simulate", flaky)
    out = random_search(problem, budget=50)
    assert out.interrupted and out.simulations == 6 and out.best_d is not None
    assert np.isfinite(out.best_value)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"dbar": 0.0}, "dbar must be a finite number > 0, got 0.0"),
        ({"dbar": -1.0}, "dbar must be"),
        ({"horizon": 0.005}, "horizon must be >= one grid step"),
        ({"horizon": 1.005}, "worstcase.grid must divide the horizon 1.005 s, got 0.01"),
        ({"objective": "worst"}, "objective must be one of peak, energy, final, drift"),
        ({"method": "newton"}, "method must be one of ocp, global, random"),
        ({"budget": 0}, "budget must be an integer >= 1, got 0"),
        ({"controller": "pid"}, "controller must be one of"),
        ({"objective": "drift", "controller": "fixed"}, "needs an adaptive controller"),
    ],
)
def test_bad_input_one_line(kw: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {
        "controller": "fixed",
        "objective": "peak",
        "dbar": 1.0,
        "horizon": 1.0,
        "grid": 0.01,
        "dt": 0.001,
    }
    args.update(kw)
    with pytest.raises(ParameterError, match=match) as err:
        validate(**args)
    assert "\n" not in str(err.value)


def test_window_start_beyond_horizon_is_an_error(linear: Any, fake: Any) -> None:
    study = with_overrides(linear[0], {"worstcase.window_start": 2.0})
    with pytest.raises(ParameterError, match="window_start must be < the horizon 1.0 s"):
        build_problem(study, controller="fixed", loop=linear[1], simulator=fake.rk4, horizon=1.0)


def test_window_restricts_the_peak(linear: Any, fake: Any) -> None:
    study = with_overrides(linear[0], {"worstcase.window_start": 2.5})
    problem = build_problem(study, controller="fixed", loop=linear[1], simulator=fake.rk4)
    d = np.zeros(problem.n_cells)
    d[:10] = 1.0  # a pulse at the start: its response has decayed by the window
    traj = problem.simulate(d)
    assert problem.value(traj) == pytest.approx(np.max(np.abs(traj.y[traj.t >= 2.5])), rel=1e-12)
    assert problem.value(traj) < np.max(np.abs(traj.y))


def test_square_wave_family_at_resonance(linear: Any, fake: Any) -> None:
    """A square wave at the damped frequency is close to the bang-bang optimum of this loop."""
    from workbench.worstcase.search.global_search import frequency_range

    problem = _problem(linear, fake)
    sigma, wd = fake.closed_form(*CASE)
    f_lo, f_hi = frequency_range(problem)
    u = np.log(wd / (2 * np.pi) / f_lo) / np.log(f_hi / f_lo)
    best = max(
        problem.value(problem.simulate(family_signal(problem, "square", np.array([u, ph]))))
        for ph in np.linspace(0, 1, 16, endpoint=False)
    )
    assert 0.9 * linear[2] < best <= linear[2] * (1 + 1e-6)


class _StopAfter:
    """A progress sink that raises KeyboardInterrupt at its n-th report (as Ctrl-C would)."""

    def __init__(self, n: int) -> None:
        self.n, self.count = n, 0

    def step(self, message: str = "", *, advance: int = 1, force: bool = False) -> None:
        self.n -= 1
        if self.n <= 0:
            raise KeyboardInterrupt


@pytest.mark.parametrize("method", ["ocp", "global"])
def test_interrupt_every_method(linear: Any, fake: Any, method: str) -> None:
    study = linear[0]
    loop = fake.loop(*CASE, adaptive=True)
    problem = build_problem(study, controller="mrac", loop=loop, simulator=fake.rk4)
    if method == "ocp":
        out = solve_ocp(problem, budget=50, starts=2, progress=_StopAfter(3))
    else:
        out = global_search(problem, budget=50, progress=_StopAfter(3))
    assert out.interrupted and len(out.history) == 3 and out.simulations <= 4
    assert np.isfinite(out.best_value) and problem.feasible(out.best_d)


def test_default_grid_reaches_the_continuous_l1_bound_on_a_fast_loop(
    small_study: Any, fake: Any
) -> None:
    """A 60 rad/s mode: the old 0.01 s grid caps the search near 98.6 % of the continuous bound;
    the default ("auto") grid, derived from the loop, reaches 99.9 % of bounds.l1_continuous."""
    from workbench.worstcase.search.driver import resimulate, run_method

    case = (60.0, 0.02, 2.0, 0.5, 1.0)
    loop = fake.loop(*case)
    study = with_overrides(small_study, {"worstcase.horizon": HORIZON, "worstcase.grid": "auto"})
    lin = bounds.linearise(loop)
    assert lin is not None
    exact = bounds.l1_continuous(lin, horizon=HORIZON)
    assert exact == pytest.approx(fake.l1(*case, T=HORIZON), rel=1e-9)
    assert bounds.l1_grid(lin, horizon=HORIZON, grid=0.01)[0] < 0.99 * exact
    problem = build_problem(study, controller="fixed", loop=loop, jit=False)
    assert problem.grid_method == "fastest_dynamics"
    assert problem.extra["grid"]["omega_max_rad_s"] == pytest.approx(
        math.sqrt(60.0**2 + 2.0 * 0.5 * 1.0), rel=1e-9
    )
    out = run_method(problem, "ocp", budget=study.worstcase.budget, quiet=True)
    assert 0.999 * exact <= out.best_value <= exact * (1 + 1e-6)
    check = resimulate(problem, out.best_d)  # CVODES, restarted at the switches only
    assert 0.999 * exact <= check["value"] <= exact * (1 + 1e-6)
    assert check["rel_diff"] < 1e-6  # RK4 at omega h = 0.06: (omega h)^4 ~ 1e-7


def test_user_grid_is_kept_and_auto_grid_of_an_adaptive_loop(small_study: Any, fake: Any) -> None:
    user = build_problem(small_study, controller="fixed", loop=fake.loop(*CASE), jit=False)
    assert (user.grid, user.dt, user.grid_method) == (0.01, 1e-3, "user")
    study = with_overrides(small_study, {"worstcase.grid": "auto"})
    adaptive = fake.loop(*CASE, adaptive=True)
    wc = build_problem(study, controller="mrac", loop=adaptive, jit=False, simulator=fake.rk4)
    assert (wc.grid, wc.grid_method) == (pytest.approx(NONLINEAR_GRID), "nonlinear_default")


@pytest.mark.parametrize("omega, cells", [(6.0, 10), (60.0, 2), (200.0, 1)])
def test_auto_grid_of_a_nonlinear_loop_follows_its_fastest_mode(
    small_study: Any, fake: Any, omega: float, cells: int
) -> None:
    """At rest the adaptive fake loop is xdd + 2 zeta omega xd + (omega^2 + b c k) x = 0, whose
    fastest mode is sqrt(omega^2 + b c k) (closed form). The grid is the coarsest multiple of dt,
    at most NONLINEAR_GRID, that turns it by at most NONLINEAR_PHASE_PER_CELL; never below dt."""
    study = with_overrides(small_study, {"worstcase.grid": "auto"})
    loop = fake.loop(omega, 0.05, 2.0, 0.5, 1.0, adaptive=True)
    wc = build_problem(study, controller="mrac", loop=loop, jit=False, simulator=fake.rk4)
    rate = math.sqrt(omega**2 + 2.0 * 0.5 * 1.0)
    assert wc.extra["grid"]["omega_max_rad_s"] == pytest.approx(rate, rel=1e-9)
    assert wc.grid_method == "nonlinear_default" and wc.dt == 1e-3
    assert wc.grid == pytest.approx(cells * wc.dt, rel=1e-12)
    assert cells == 1 or rate * wc.grid <= NONLINEAR_PHASE_PER_CELL
    coarsest = round(NONLINEAR_GRID / wc.dt)
    assert cells == coarsest or rate * (cells + 1) * wc.dt > NONLINEAR_PHASE_PER_CELL


@pytest.mark.slow
def test_the_truth_plants_auto_grid_finds_the_higher_peak() -> None:
    """The three-mode truth plant (fastest mode 117.7 rad/s): the auto grid, 1 ms, finds a worst
    peak of mrac_smc at least 3 % above the 0.01 s grid's (0.04012 against 0.03855 measured;
    the attack tests check that found peaks stay below the certified bounds)."""
    from workbench.study.model import load_study
    from workbench.worstcase.search.driver import run_method

    study = with_overrides(load_study(), {"worstcase.plant": "truth"})
    found = {}
    for grid in ("auto", 0.01):
        p = build_problem(with_overrides(study, {"worstcase.grid": grid}), controller="mrac_smc")
        found[grid] = run_method(p, "ocp", budget=study.worstcase.budget, quiet=True).best_value
    assert p.grid == 0.01 and found["auto"] >= 1.03 * found[0.01]


def test_the_searched_horizon_is_the_certified_horizon(small_study: Any, fake: Any) -> None:
    """The search scores n_steps * dt seconds, the certificates cover problem.horizon: equal."""
    for grid in (0.01, 0.02, "auto"):
        study = with_overrides(small_study, {"worstcase.grid": grid})
        p = build_problem(study, controller="fixed", loop=fake.loop(*CASE), jit=False)
        assert p.n_cells * p.grid == pytest.approx(p.horizon, rel=1e-12)
        assert p.n_steps * p.dt == pytest.approx(p.horizon, rel=1e-12)
    # a user grid that does not divide an overriding horizon is refused, not rounded
    with pytest.raises(ParameterError, match="worstcase.grid must divide the horizon"):
        build_problem(small_study, controller="fixed", loop=fake.loop(*CASE), horizon=1.005)


def test_cvodes_stops_on_a_diverging_loop(fake: Any) -> None:
    """u = +1000 y on the 6 rad/s mode: a real pole at about +31 rad/s. The re-simulation stops
    once the state passes DIVERGED (instead of CVODES crawling towards overflow) and reads inf
    from there; before that it matches the closed-form growth."""
    from workbench.worstcase.search import resimulation as segments

    loop = fake.loop(6.0, 0.05, 2.0, 0.5, -1000.0)
    grid, n = 0.01, 600  # 6 s
    x, y = segments.cvodes_cells(loop, np.ones(n), grid=grid)
    lin = bounds.linearise(loop)
    assert lin is not None and not lin.stable
    crossed = np.flatnonzero(~np.isfinite(y))
    assert crossed.size > 0 and np.all(np.isinf(x[:, crossed[0] :]))
    assert np.max(np.abs(x[:, : crossed[0]])) < segments.DIVERGED * 1e4
    k = crossed[0] // 2  # well before: CVODES against the matrix exponential
    t = (k + 1) * grid
    big = np.block([[lin.A, lin.B], [np.zeros((1, lin.A.shape[0] + 1))]])
    expected = (lin.C @ scipy.linalg.expm(big * t)[: lin.A.shape[0], -1:]).item()
    assert y[k] == pytest.approx(expected, rel=1e-8)


def test_auto_grid_beyond_the_step_limit_is_a_parameter_error(
    small_study: Any, fake: Any, monkeypatch: Any
) -> None:
    from workbench.worstcase import grid

    monkeypatch.setattr(grid, "MAX_STEPS", 1000)
    study = with_overrides(small_study, {"worstcase.grid": "auto"})  # 2 s: 2000 cells needed
    with pytest.raises(ParameterError, match="worstcase.grid = 'auto' needs 2000 cells"):
        build_problem(study, controller="fixed", loop=fake.loop(*CASE), jit=False)


def test_the_objective_read_into_numpy_is_casadis_own_answer(linear: Any, fake: Any) -> None:
    """The search reads the objective, gradient and response through buffers: the same bits
    as CasADi's own conversion of its outputs."""
    from workbench.worstcase.problem import Tracker
    from workbench.worstcase.search.ocp import _Functions

    study, _, _ = linear
    loop = fake.loop(*CASE, adaptive=True)
    problem = build_problem(study, controller="mrac", loop=loop, simulator=fake.rk4)
    fun = _Functions(problem, fast=False)
    rng = np.random.default_rng(5)
    d = problem.dbar * rng.choice([-1.0, 1.0], problem.n_cells)
    pick = np.zeros(problem.n_steps)
    pick[problem.n_steps // 2] = 1.0
    tracker = Tracker(problem, 2)
    J, g = fun.evaluate(problem, tracker, d, pick)
    J_dm, g_dm, y_dm, xf_dm = fun.fg(d, pick)
    assert J == float(J_dm) and np.array_equal(g, np.array(g_dm).ravel())
    assert np.array_equal(fun.last.y, np.array(y_dm).ravel())
    assert np.array_equal(fun.last.x_final, np.array(xf_dm).ravel())
    assert np.any(g != 0) and tracker.simulations == 1


@pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")
def test_simulating_compiles_no_derivatives_until_a_gradient_is_taken(
    small_study: Any, tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    study = with_overrides(small_study, {"worstcase.horizon": 0.5})
    problem = build_problem(study, controller="open_loop", objective="peak", jit=True)
    # the exact optimum of a linear loop only simulates: one library, without derivatives
    out = solve_ocp(problem, budget=10, starts=1)
    assert out.details["solver"] == "exact_linear" and out.simulations == 1
    assert "fast_simulator" not in problem.__dict__
    assert len(list((tmp_path / "jit").glob("*.so"))) == 1
    plain = problem.simulate(out.best_d)
    # a problem with another dbar shares the simulator it has
    assert problem.with_dbar(0.5).plain_simulator is problem.plain_simulator
    # the gradient method compiles the derivatives; its forward code gives the same bits
    ascent = solve_ocp(problem, budget=10, starts=1, solver="sign")
    assert ascent.gradients == 2 and "fast_simulator" in problem.__dict__
    assert len(list((tmp_path / "jit").glob("*.so"))) == 2
    # a problem that differentiates first simulates with that same library
    other = build_problem(study, controller="open_loop", objective="peak", jit=True)
    solve_ocp(other, budget=10, starts=1, solver="sign")
    assert other.plain_simulator is other.fast_simulator
    again = other.simulate(out.best_d)
    assert np.array_equal(again.y, plain.y) and np.array_equal(again.x_final, plain.x_final)
    assert ascent.best_value == pytest.approx(out.best_value, rel=1e-9)


def test_searches_of_one_loop_at_several_dbar_share_one_target(
    linear: Any, fake: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The objective and its gradient are built once per target in a process
    (``ocp._functions``): every dbar of one loop reuses it, and each search finds exactly what
    a search that builds its own target finds; another target (the drift objective, another
    initial state) gets its own."""
    from dataclasses import replace

    from workbench.sim import reuse
    from workbench.worstcase.search import ocp

    study, _, _ = linear
    loop = fake.loop(*CASE, adaptive=True)
    problem = build_problem(study, controller="mrac", loop=loop, simulator=fake.rk4)
    ocp._BUILT.clear()
    built: list[Any] = []
    real = ocp._Functions.__init__

    def counted(self: Any, *args: Any, **kwargs: Any) -> None:
        built.append(self)
        real(self, *args, **kwargs)

    monkeypatch.setattr(ocp._Functions, "__init__", counted)
    shared = [solve_ocp(problem.with_dbar(b), budget=6, starts=2) for b in (0.5, 1.0, 2.0)]
    assert len(built) == 1
    with reuse.uncached():
        alone = [solve_ocp(problem.with_dbar(b), budget=6, starts=2) for b in (0.5, 1.0, 2.0)]
    assert len(built) == 4  # uncached: one each
    for a, b in zip(shared, alone, strict=True):
        assert a.best_value == b.best_value and np.array_equal(a.best_d, b.best_d)
    drift = build_problem(
        study, controller="mrac", objective="drift", loop=loop, simulator=fake.rk4
    )
    solve_ocp(drift, budget=4, starts=1)
    moved = replace(loop, x0=np.asarray(loop.x0, float) + 1e-3)
    other = build_problem(study, controller="mrac", loop=moved, simulator=fake.rk4)
    solve_ocp(other, budget=4, starts=1)
    assert len(built) == 6  # the drift's target and the moved start's are their own
    solve_ocp(problem.with_dbar(3.0), budget=4, starts=1)
    assert len(built) == 6  # and the first is still kept
