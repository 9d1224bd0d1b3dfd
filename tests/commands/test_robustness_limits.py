"""Work and memory limits: a stiff CVODES run and an oversized Monte Carlo or sweep fail fast.

A loop stiffer than ``simulation.dt`` resolves makes CVODES give up within one step (its cap,
:func:`workbench.sim.integrators.cvodes_step_limit`), instead of grinding through the horizon;
the paper's loops stay far below that cap. A Monte Carlo run or a sweep whose estimated memory
exceeds what is available is refused before anything is computed or written.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from workbench.commands.cli import main
from workbench.control.loop import build_closed_loop
from workbench.errors import ParameterError
from workbench.plant.from_study import plant_for
from workbench.sim.integrators import cvodes_step_limit
from workbench.sim.signals import scenario_signals
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides

SHORT = {"scenarios.fig2.duration": 1.0, "scenarios.fig2.control_on": 0.5}


def _one_error(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("workbench: error: ") and captured.err.count("\n") == 1
    return captured.err


def test_the_papers_loop_needs_a_tenth_of_the_cvodes_step_cap() -> None:
    """CVODES restarted every 1 ms on the paper's mrac_smc loop (control on from 0.1 s)."""
    study = with_overrides(
        load_study(), {"scenarios.fig2.duration": 0.3, "scenarios.fig2.control_on": 0.1}
    )
    plant = plant_for(study, "design")
    loop = build_closed_loop(study, controller="mrac_smc", plant=plant, eta=2.0)
    d, r, on = scenario_signals(study, "fig2", plant)
    x, p = ca.MX.sym("x", loop.n_states), ca.MX.sym("p", 3)
    dae = {"x": x, "p": p, "ode": loop.rhs(x, p[0], p[1], p[2])[0]}
    opts = {"abstol": 1e-14, "reltol": 1e-12, "max_num_steps": 100_000}
    integ = ca.integrator("probe", "cvodes", dae, 0.0, 1e-3, opts)
    state, most = np.asarray(loop.x0, float), 0
    for k in range(d.size):
        state = np.array(integ(x0=state, p=[d[k], r[k], on[k]])["xf"]).ravel()
        most = max(most, int(integ.stats()["nsteps"]))
    cap = cvodes_step_limit(1e-3)
    assert 10 <= most <= 60  # measured 20-36 over the paper's figures
    assert 200 <= cap <= 1000  # 360 with CasADi 3.8's CVODES
    assert cap >= 5 * most


def test_cvodes_agrees_with_rk4_under_the_cap() -> None:
    study = with_overrides(load_study(), {**SHORT, "simulation.method": "cvodes"})
    cv = simulate_scenario(study, "fig2", "mrac_smc", jit=False)
    rk = simulate_scenario(study, "fig2", "mrac_smc", method="rk4", jit=False)
    assert cv.divergence is None and rk.divergence is None
    scale = np.max(np.abs(rk.tip))
    assert scale > 1e-6  # 1.5e-5 m
    assert np.max(np.abs(cv.tip - rk.tip)) < 1e-6 * scale  # measured 5e-8 of the peak


def test_a_stiff_cvodes_run_is_one_line_exit_2_and_ends_quickly(tmp_path: Path, capsys) -> None:
    """Adaptation gain 1e6 and amplitude 100: the states stay bounded (about 360), far below
    the divergence threshold, but CVODES needed 330 internal steps per 1 ms step on average
    once the adaptation started; uncapped, 40 s took minutes per controller."""
    text = DEFAULT_STUDY.read_text()
    for old, new in [
        ('method = "rk4"', 'method = "cvodes"'),
        ("gamma = [18.0, 10.0, 10.0, 10.0]", "gamma = [1.0e6, 1.0e6, 1.0e6, 1.0e6]"),
        ("duration = 40.0", "duration = 1.0"),
        ("control_on = 5.0", "control_on = 0.5"),
        ('kind = "natural", amplitude = 1.0', 'kind = "natural", amplitude = 100.0'),
    ]:
        assert old in text
        text = text.replace(old, new)
    study = tmp_path / "stiff.toml"
    study.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", str(study), "--scenario", "fig2", "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert err.startswith(
        "workbench: error: simulation.method = 'cvodes' needs more than "
        f"{cvodes_step_limit(1e-3)} internal steps in one simulation.dt = 0.001 s step of the "
        "mrac loop of scenarios.fig2 (design plant)"
    )
    assert "mrac.gamma = [1e+06, 1e+06, 1e+06, 1e+06]" in err
    assert not out.exists()


def test_the_stiff_loop_is_bounded_where_cvodes_gives_up() -> None:
    """The refusal is not a hidden divergence: CVODES without the cap keeps the states
    bounded up to where the capped run gives up (at 0.71 s: 0.21 s of adaptation), far
    below 1e8."""
    study = with_overrides(
        load_study(),
        {
            "mrac.gamma": [1e6] * 4,
            "scenarios.fig2.excitation.amplitude": 100.0,
            "scenarios.fig2.duration": 0.8,
            "scenarios.fig2.control_on": 0.5,
            "simulation.method": "cvodes",
        },
    )
    with pytest.raises(ParameterError, match="needs more than"):
        simulate_scenario(study, "fig2", "mrac")
    plant = plant_for(study, "design")
    loop = build_closed_loop(study, controller="mrac", plant=plant, eta=2.0)
    d, r, on = scenario_signals(study, "fig2", plant)
    x, p = ca.MX.sym("x", loop.n_states), ca.MX.sym("p", 3)
    dae = {"x": x, "p": p, "ode": loop.rhs(x, p[0], p[1], p[2])[0]}
    opts = {"abstol": 1e-14, "reltol": 1e-12, "max_num_steps": 100_000}
    integ = ca.integrator("probe", "cvodes", dae, 0.0, 1e-3, opts)
    state, most, peak = np.asarray(loop.x0, float), 0, 0.0
    for k in range(d.size):
        state = np.array(integ(x0=state, p=[d[k], r[k], on[k]])["xf"]).ravel()
        most = max(most, int(integ.stats()["nsteps"]))
        peak = max(peak, float(np.max(np.abs(state))))
    assert most > cvodes_step_limit(1e-3)  # the cap is what stops it
    assert 1.0 < peak < 1e4  # bounded: far from simulation.divergence_threshold = 1e8


def test_the_memory_estimate_of_a_monte_carlo_run_and_a_sweep() -> None:
    """By hand from the documented estimate: 40 000 steps, four lanes with no state history at
    4 + 0 values of 32 bytes a step, 48 bytes per collected value."""
    from workbench.pipeline.sweep_points import grid
    from workbench.pipeline.sweeps import memory_bytes
    from workbench.sim.monte_carlo import memory_bytes as mc_bytes

    lanes = 40_000 * 4 * 4 * 32  # 20 480 000
    assert mc_bytes(40_000, 100, 1) == lanes + 100 * 5 * 48
    assert mc_bytes(40_000, 100, 4) == 5 * lanes + 100 * 5 * 48  # four forks and the parent
    study = load_study()
    chunk = lanes + 50 * 5 * 48  # one Monte Carlo chunk of 50 seeds in a worker
    collected = 100 * 6 * 4 * 48  # 100 seeds x 6 controllers x 4 metrics
    assert memory_bytes(study, "fig3", grid(study, [], []), 100, 2) == (
        2 * chunk + collected,
        40_000,
    )
    # a scenario at every controller per worker: 15 states (the filtered differentiator's
    # counted) + 4 rows, 32 bytes each, 6 controllers; the longest duration counts
    points = grid(study, ["scenarios.fig3.duration"], [[10.0, 80.0]])
    assert memory_bytes(study, "fig3", points, None, 3) == (
        3 * 80_000 * 19 * 32 * 6 + 2 * 6 * 4 * 48,
        80_000,
    )


class _Computed(Exception):
    """Raised by the stand-in for the executor: the sweep got past its memory check."""


def test_a_sweep_beyond_memory_is_refused_before_any_work(monkeypatch, capsys) -> None:
    import workbench.pipeline.sweeps as sweep
    import workbench.runtime.limits as limits

    def computed(*args: object, **kwargs: object) -> None:
        raise _Computed

    monkeypatch.setattr(sweep, "run_tasks", computed)
    need, _ = sweep.memory_bytes(load_study(), "fig3", [{}], 100, 2)
    assert need == 2 * (40_000 * 4 * 4 * 32 + 50 * 5 * 48) + 100 * 6 * 4 * 48
    monkeypatch.setattr(limits, "available_memory", lambda: need - 1)
    assert main(["sweep", "--scenario", "fig3", "--seeds", "100", "--json"]) == 2
    err = _one_error(capsys)
    assert err.startswith(
        "workbench: error: --seeds 100 at 1 point on 2 workers (--workers) with "
        "scenarios.fig3.duration / simulation.dt = 40000 steps must fit in memory: it needs "
        "about 0.0383 GiB, more than the 0.0383 GiB available"
    )
    # one worker needs half as much: the check passes and the tasks would run
    with pytest.raises(_Computed):
        sweep.run_sweep(
            study=load_study(), param=[], values=[], scenario="fig3", seeds=100, workers=1
        )
    # a grid of scenario runs, two workers, each holding six controllers' trajectories
    monkeypatch.setattr(limits, "available_memory", lambda: 10**8)
    argv = ["sweep", "--scenario", "fig2", "--param", "scenarios.fig2.eta", "--values", "1,2"]
    assert main(argv) == 2
    assert "2 points on 2 workers (--workers)" in _one_error(capsys)


def test_a_monte_carlo_run_beyond_memory_is_refused_before_building(monkeypatch) -> None:
    import workbench.runtime.limits as limits
    import workbench.sim.monte_carlo as mc

    def built(*args: object, **kwargs: object) -> None:
        raise _Computed

    monkeypatch.setattr(mc, "build_closed_loop", built)
    monkeypatch.setattr(limits, "available_memory", lambda: mc.memory_bytes(40_000, 200, 4) - 1)
    with pytest.raises(ParameterError) as info:
        mc.monte_carlo(load_study(), "fig3", "mrac_smc", list(range(200)), processes=4)
    assert str(info.value).startswith(
        "200 seeds of scenarios.fig3.duration / simulation.dt = 40000 steps on 4 processes must "
        "fit in memory"
    )
    with pytest.raises(_Computed):  # on 3 processes it fits
        mc.monte_carlo(load_study(), "fig3", "mrac_smc", list(range(200)), processes=3)
