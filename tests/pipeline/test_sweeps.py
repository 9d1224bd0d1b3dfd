"""Sweeps: grid order, metrics against direct simulation, executors agree, seeds, bad input."""

from __future__ import annotations

import functools
import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from workbench.commands.cli import main
from workbench.commands.sweep import format_text
from workbench.control.loop import CONTROLLERS
from workbench.errors import ParameterError, WorkbenchWarning
from workbench.figures.sweep import sweep_figure
from workbench.pipeline import sweeps as sweep
from workbench.results.record import Result
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides

try:
    import distributed  # noqa: F401

    HAVE_DASK = True
except ImportError:
    HAVE_DASK = False

SHORT = {
    "simulation.jit": False,
    "scenarios.fig4.duration": 1.0,
    "scenarios.fig4.control_on": 0.3,
    "scenarios.fig5.duration": 1.0,
    "scenarios.fig5.control_on": 0.3,
}


@pytest.fixture(scope="module")
def study():
    return with_overrides(load_study(), SHORT)


@pytest.fixture(scope="module")
def eta_sweep(study):
    return sweep.run_sweep(
        study=study, param=["scenarios.fig4.eta"], values=[[0.0, 4.0]], scenario="fig4", quiet=True
    )


@pytest.fixture()
def short_study_file(tmp_path):
    text = DEFAULT_STUDY.read_text()
    text = text.replace("duration = 40.0", "duration = 0.5").replace(
        "control_on = 5.0", "control_on = 0.2"
    )
    text = text.replace("jit = true", "jit = false")
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_grid_is_the_product_in_order_with_types_kept(study) -> None:
    points = sweep.grid(study, ["scenarios.fig4.eta", "beam.elements"], [[1.0, 0.5], [6.0, 8.0]])
    assert points == [
        {"scenarios.fig4.eta": 1.0, "beam.elements": 6},
        {"scenarios.fig4.eta": 1.0, "beam.elements": 8},
        {"scenarios.fig4.eta": 0.5, "beam.elements": 6},
        {"scenarios.fig4.eta": 0.5, "beam.elements": 8},
    ]
    assert all(isinstance(p["beam.elements"], int) for p in points)


def test_point_metrics_equal_a_direct_simulation(study, eta_sweep) -> None:
    points = eta_sweep.data["points"]
    assert [p["params"] for p in points] == [
        {"scenarios.fig4.eta": 0.0},
        {"scenarios.fig4.eta": 4.0},
    ]
    assert eta_sweep.data["complete"] and all(p["status"] == "done" for p in points)
    for p in points:
        variant = with_overrides(study, p["params"])
        for controller in ("mrac", "mrac_smc"):
            tr = simulate_scenario(variant, "fig4", controller)
            after = tr.t >= 0.3 - 1e-12
            rms_after = float(
                np.sqrt(np.mean(tr.tip[after] ** 2))
            )  # independent of the metric code
            got = p["metrics"][controller]
            np.testing.assert_allclose(got["rms_after_on"], rms_after, rtol=1e-12)
            np.testing.assert_allclose(got["peak"], float(np.max(np.abs(tr.tip))), rtol=1e-12)
            np.testing.assert_allclose(
                got["control_rms"], float(np.sqrt(np.mean(tr.u**2))), rtol=1e-12
            )
    # eta only acts on the SMC: the other controllers do not move, mrac_smc does
    a, b = (p["metrics"] for p in points)
    assert a["mrac"] == b["mrac"] and a["open_loop"] == b["open_loop"]
    assert a["mrac_smc"]["rms_after_on"] == a["mrac"]["rms_after_on"]  # eta = 0: no compensator
    assert b["mrac_smc"]["rms_after_on"] != a["mrac_smc"]["rms_after_on"]


def test_result_round_trips_and_draws(eta_sweep, tmp_path) -> None:
    eta_sweep.save(tmp_path / "r")
    loaded = Result.load(tmp_path / "r")
    assert loaded.data == eta_sweep.data
    fig = sweep_figure(loaded)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert len(fig.axes[0].lines) == len(loaded.data["points"][0]["metrics"])
    header, rows = sweep.table(loaded)
    assert header[0] == "scenarios.fig4.eta" and header[-1] == "status" and len(rows) == 2
    # saved JSON sorts keys; the table keeps the controllers' own order
    assert header[1:-1] == [f"{c}.rms_after_on" for c in CONTROLLERS]
    assert "scenarios.fig4.eta" in format_text(loaded)


@pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not installed")
def test_dask_and_local_executors_give_identical_points(study, eta_sweep) -> None:
    on_dask = sweep.run_sweep(
        study=study,
        param=["scenarios.fig4.eta"],
        values=[[0.0, 4.0]],
        scenario="fig4",
        executor="dask",
        quiet=True,
    )
    assert on_dask.data["executor"] == "dask"
    for a, b in zip(on_dask.data["points"], eta_sweep.data["points"], strict=True):
        assert a == b, (a, b)


def test_monte_carlo_over_seeds_matches_per_seed_runs(study) -> None:
    result = sweep.run_sweep(study=study, param=[], values=[], scenario="fig5", seeds=3, quiet=True)
    (point,) = result.data["points"]
    assert point["status"] == "done" and point["seeds_done"] == 3
    samples = result.arrays["mrac_smc.rms_after_on"]
    assert samples.shape == (1, 3)
    for seed in range(3):
        variant = with_overrides(study, {"scenarios.fig5.noise.seed": seed})
        tr = simulate_scenario(variant, "fig5", "mrac_smc")
        direct = float(np.sqrt(np.mean(tr.tip[tr.t >= 0.3 - 1e-12] ** 2)))
        np.testing.assert_allclose(samples[0, seed], direct, rtol=1e-12)
    stats = point["metrics"]["mrac_smc"]["rms_after_on"]
    np.testing.assert_allclose(stats["mean"], samples.mean(), rtol=1e-14)
    np.testing.assert_allclose(stats["std"], samples.std(ddof=1), rtol=1e-12)
    np.testing.assert_allclose(stats["q50"], np.median(samples), rtol=1e-14)
    assert len(set(samples.ravel())) == 3  # the seeds really differ
    assert isinstance(sweep_figure(result), Figure)


def test_interruption_returns_completed_points_marked_incomplete(study, monkeypatch) -> None:
    real = sweep.run_tasks

    def interrupted(fn, tasks, **kw):
        def stop(index, value):
            raise KeyboardInterrupt

        return real(fn, tasks, **{**kw, "on_result": stop})

    monkeypatch.setattr(sweep, "run_tasks", interrupted)
    result = sweep.run_sweep(
        study=study,
        param=["scenarios.fig4.eta"],
        values=[[0.0, 1.0, 2.0]],
        scenario="fig4",
        quiet=True,
    )
    data = result.data
    assert not data["complete"] and data["interrupted"] and data["tasks_done"] == 1
    statuses = [p["status"] for p in data["points"]]
    assert statuses.count("done") == 1 and statuses.count("missing") == 2
    assert all((p["metrics"] is None) == (p["status"] == "missing") for p in data["points"])
    assert "INCOMPLETE" in format_text(result)


@pytest.mark.parametrize(
    ("param", "values", "message"),
    [
        (["smc.etta"], [[1.0]], "did you mean 'eta'"),
        (["smc.derivative"], [[1.0]], "must name a numeric field"),
        (["smc"], [[1.0]], "a whole section"),
        (["beam.elements"], [[6.5]], "values of beam.elements must be integers, got 6.5"),
        (["smc.eta"], [["big"]], "values of smc.eta must be numbers, got 'big'"),
        (["smc.eta"], [[float("nan")]], "must be finite numbers"),
        (["smc.eta"], [[-1.0]], "smc.eta must be a number >= 0"),
        (["smc.eta", "smc.lam"], [[1.0]], "2 --param and 1 --values"),
        (["smc.eta", "smc.eta"], [[1.0], [2.0]], "must not repeat"),
        (["smc.eta"], [[]], "at least one number"),
        ([], [], "--param must be given at least once"),
    ],
)
def test_bad_input_is_a_parameter_error(study, param, values, message) -> None:
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        sweep.run_sweep(study=study, param=param, values=values, scenario="fig4", quiet=True)


def test_seeds_need_a_noisy_scenario(study) -> None:
    with pytest.raises(ParameterError, match="--seeds needs a scenario with noise.*fig3, fig5"):
        sweep.run_sweep(study=study, param=[], values=[], scenario="fig4", seeds=2, quiet=True)
    with pytest.raises(ParameterError, match="scenario must be one of"):
        sweep.run_sweep(study=study, param=["smc.eta"], values=[[1.0]], scenario="fig9", quiet=True)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--param", "smc.eta"], "1 --param and 0 --values"),
        (["--param", "smc.eat", "--values", "1"], "did you mean 'eta'"),
        (
            ["--param", "smc.eta", "--values", "1,x"],
            "--values must be comma-separated finite numbers",
        ),
        (
            [
                "--param",
                "scenarios.fig4.eta",
                "--values",
                "1",
                "--executor",
                "dask",
                "--scheduler",
                "tcp://127.0.0.1:9",
            ],
            "--scheduler must be the address of a reachable dask scheduler",
        ),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(short_study_file, extra, message, capsys) -> None:
    if "dask" in extra and not HAVE_DASK:
        pytest.skip("dask.distributed is not installed")
    argv = ["sweep", str(short_study_file), "--scenario", "fig4", *extra, "--json"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and message in captured.err


def test_cli_json_has_points_in_grid_order(short_study_file, capsys) -> None:
    argv = ["sweep", str(short_study_file), "--scenario", "fig4", "--param", "smc.lam"]
    argv += ["--values", "4,2", "--param", "scenarios.fig4.eta", "--values", "0,4", "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert [tuple(p["params"].values()) for p in doc["points"]] == [
        (4.0, 0.0),
        (4.0, 4.0),
        (2.0, 0.0),
        (2.0, 4.0),
    ]
    assert all(
        set(p["metrics"]) >= {"open_loop", "fixed", "mrac", "mrac_smc"} for p in doc["points"]
    )
    assert "[sweep 4/4]" in captured.err  # progress on stderr


def test_the_paper_study_lists_a_valid_cheap_sweep() -> None:
    sweeps = load_study().sweeps
    assert sweeps, "studies/paper.toml should list a sweep for the report"
    first = sweeps[0]
    assert first.param == "scenarios.fig4.eta" and first.scenario == "fig4"
    assert sweep.grid(load_study(), [first.param], [list(first.values)])


@pytest.mark.slow
def test_ctrl_c_on_the_cli_prints_the_completed_points(short_study_file) -> None:
    """A real SIGINT after the first point: the JSON still comes, marked incomplete."""
    argv = [sys.executable, "-m", "workbench", "sweep", str(short_study_file), "--scenario"]
    argv += ["fig4", "--param", "scenarios.fig4.eta", "--values", ",".join(["1"] * 12), "--json"]
    argv += ["--workers", "1"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        for line in proc.stderr:  # wait for the first finished point
            if line.startswith("[sweep 1/12]"):
                break
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    doc = json.loads(out)
    assert proc.returncode == 130
    assert doc["interrupted"] and not doc["complete"]
    done = [p for p in doc["points"] if p["status"] == "done"]
    assert 1 <= len(done) < 12
    assert all(p["metrics"] is None for p in doc["points"] if p["status"] == "missing")


@pytest.mark.slow
def test_worstcase_per_point_equals_a_direct_search(study) -> None:
    from workbench.pipeline.shared import certify_shared
    from workbench.worstcase.search.driver import search_worst_case as worstcase

    small = with_overrides(
        study, {"worstcase.horizon": 0.5, "worstcase.budget": 3, "worstcase.starts": 1}
    )
    result = sweep.run_sweep(
        study=small,
        param=["worstcase.dbar"],
        values=[[0.5, 1.0]],
        scenario="fig4",
        worstcase=True,
        quiet=True,
    )
    for p in result.data["points"]:
        assert p["status"] == "done"
        point = with_overrides(small, p["params"])
        # the point's certificate as the sweep's run computed it (the persistent cache); the
        # search, whose found peak is compared, runs anew
        certify = functools.partial(certify_shared, point.hash)
        direct = worstcase(
            study=point, controller="mrac_smc", objective="peak", certify=certify
        ).data
        assert p["worstcase"]["dbar"] == p["params"]["worstcase.dbar"]
        assert p["worstcase"]["found"] == direct["found"]
        assert "wall_s" not in p["worstcase"]  # results must not depend on the executor


def test_seed_chunks_merge_in_seed_order(study, monkeypatch) -> None:
    whole = sweep.run_sweep(study=study, param=[], values=[], scenario="fig5", seeds=3, quiet=True)
    monkeypatch.setattr(sweep, "SEED_CHUNK", 2)  # seeds [0, 1] and [2] in two tasks
    split = sweep.run_sweep(study=study, param=[], values=[], scenario="fig5", seeds=3, quiet=True)
    assert split.data["tasks_total"] == 2 and whole.data["tasks_total"] == 1
    assert split.data["points"] == whole.data["points"]
    for key, value in whole.arrays.items():
        assert np.array_equal(split.arrays[key], value), key


def test_sweeping_smc_eta_on_a_scenario_with_its_own_eta_says_it_is_inert(study) -> None:
    with pytest.warns(WorkbenchWarning, match="sweep scenarios.fig4.eta instead"):
        result = sweep.run_sweep(
            study=study, param=["smc.eta"], values=[[0.5, 3.0]], scenario="fig4", quiet=True
        )
    a, b = (p["metrics"]["mrac_smc"] for p in result.data["points"])
    assert a == b  # indeed inert: fig4's own eta = 4 is used at both points
    assert result.data["notes"] and "sweep scenarios.fig4.eta instead" in format_text(result)
