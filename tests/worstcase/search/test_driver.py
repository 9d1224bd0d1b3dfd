"""The real closed loops, the CLI, the studies and the benchmarks, on short horizons."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from workbench.bench import worstcase as bench
from workbench.commands.cli import main
from workbench.errors import ParameterError
from workbench.results.record import Result
from workbench.study.model import DEFAULT_STUDY, with_overrides
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search import driver as search

STUDY_FILE = DEFAULT_STUDY


@pytest.fixture(scope="module")
def short_file(tmp_path_factory: Any) -> Path:
    text = STUDY_FILE.read_text().replace("horizon = 20.0 ", "horizon = 1.0 ")
    assert "horizon = 1.0 " in text
    path = tmp_path_factory.mktemp("study") / "short.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("controller", ["fixed", "open_loop", "ideal"])
def test_real_linear_loops_every_method_below_bound(small_study: Any, controller: str) -> None:
    problem = build_problem(small_study, controller=controller, jit=False)
    bounds = search.problem_bounds(problem)
    assert bounds is not None
    found = {m: search.run_method(problem, m, budget=12, quiet=True) for m in search.METHODS}
    for outcome in found.values():
        assert outcome.best_value <= bounds["peak"] * (1 + 1e-6)
    assert found["ocp"].best_value >= 0.999 * bounds["peak"]


def test_adaptive_loop_has_no_bound(small_study: Any) -> None:
    problem = build_problem(small_study, controller="mrac_smc", jit=False)
    assert search.problem_bounds(problem) is None


def test_cli_json_out_and_resimulation(short_file: Path, tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "wc"
    argv = ["worstcase", str(short_file), "--controller", "fixed", "--json", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in (
        "controller",
        "objective",
        "dbar",
        "horizon_s",
        "found",
        "bound",
        "method",
        "simulations",
        "wall_s",
        "setup",
        "resimulation",
    ):
        assert key in doc
    assert doc["method"] == "ocp" and doc["horizon_s"] == 1.0
    assert doc["setup"]["controller"]["variant"] == "fixed"
    assert doc["found"] == pytest.approx(doc["bound"], rel=1e-3) and doc["found"] <= doc["bound"]
    assert doc["resimulation"]["integrator"] == "cvodes"
    assert doc["resimulation"]["rel_diff"] < 1e-6
    saved = Result.load(out)
    assert saved.data["found"] == doc["found"]
    # the default grid, from the design loop's fastest pole (|lambda| = 10 rad/s): simulation.dt
    assert doc["grid_method"] == "fastest_dynamics" and doc["grid_s"] == doc["dt_s"] == 1e-3
    assert saved.arrays["d_cells"].shape == (1000,) and saved.arrays["y"].shape == (1000,)
    assert np.max(np.abs(saved.arrays["d_cells"])) <= 1.0 + 1e-9
    assert (out / "figures" / "worstcase.png").stat().st_size > 1000
    from workbench.figures.worstcase import worstcase_figure

    fig = worstcase_figure(saved)  # drawn again from the saved result alone
    assert len(fig.axes) == 2 and "fixed" in fig.texts[0].get_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--budget", "0"], "--budget must be an integer from 1 to 100000, got 0"),
        (["--objective", "worst"], "--objective must be one of"),
        (["--method", "newton"], "--method must be one of"),
        (["--dbar", "0"], "--dbar must be a finite number > 0, got '0'"),
        (["--dbar", "-2"], "dbar must be a finite number > 0"),
        (["--objective", "drift"], "needs an adaptive controller"),
    ],
)
def test_cli_bad_input_exit_2(
    short_file: Path, capsys: Any, extra: list[str], message: str
) -> None:
    argv = ["worstcase", str(short_file), "--controller", "fixed", *extra, "--json"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_horizon_shorter_than_a_grid_step(small_study: Any) -> None:
    with pytest.raises(ParameterError, match="horizon must be >= one grid step"):
        build_problem(small_study, controller="fixed", horizon=0.001)


def test_format_text(short_file: Path, capsys: Any) -> None:
    assert (
        main(
            [
                "worstcase",
                str(short_file),
                "--controller",
                "fixed",
                "--method",
                "random",
                "--budget",
                "3",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "random: found" in text and "% of the certified bound" in text and "CVODES" in text


def test_falsification_peer_reports_unavailable(small_study: Any, monkeypatch: Any) -> None:
    import builtins

    real_import = builtins.__import__

    def no_staliro(name: str, *args: Any, **kw: Any) -> Any:
        if name == "staliro" or name.startswith("staliro."):
            raise ImportError("No module named 'staliro'")
        return real_import(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_staliro)
    short = with_overrides(small_study, {"worstcase.horizon": 0.5})
    out = bench.falsification_peer(short, budget=4)
    assert out["peer"] == "unavailable" and "staliro" in out["reason"]
    assert out["workbench_simulations"] == 4 and out["workbench_found"] <= out["bound"]


def test_worstcase_linear_benchmark_reaches_bound(small_study: Any) -> None:
    auto = with_overrides(small_study, {"worstcase.grid": "auto", "worstcase.horizon": 1.0})
    loops = (("fixed", "design"), ("ideal", "truth"))
    out = bench.worstcase_linear(auto, loops=loops, jit=False)
    assert {"workbench_s", "peer", "peer_s", "ratio"} <= set(out)
    assert [(r["controller"], r["plant"]) for r in out["loops"]] == list(loops)
    for row in out["loops"]:
        assert row["grid_method"] == "fastest_dynamics"
        assert 0.999 <= row["fraction"] and row["found"] <= row["bound"] * (1 + 1e-6)
    assert out["fraction"] == min(r["fraction"] for r in out["loops"])


def test_falsification_peer_runs_staliro(small_study: Any) -> None:
    pytest.importorskip("staliro")
    short = with_overrides(small_study, {"worstcase.horizon": 1.0})
    out = bench.falsification_peer(short, budget=4)
    assert out["peer_simulations"] == 4 and out["workbench_simulations"] == 4
    assert 0 < out["peer_found"] <= out["bound"] * (1 + 1e-6)
    assert out["peer_found_trace"] == pytest.approx(out["peer_found"], rel=0.05)


@pytest.mark.slow
def test_worstcase_studies_on_a_short_horizon(small_study: Any) -> None:
    from workbench.pipeline.studies import worstcase_studies

    short = with_overrides(small_study, {"worstcase.horizon": 1.0})
    res = worstcase_studies(short, budget=3)
    data = res.data
    peaks = data["cross"]["peaks"]
    assert set(peaks) == {"mrac_signal", "mrac_smc_signal"}
    assert all(v > 0 for row in peaks.values() for v in row.values())
    assert data["plants"]["truth_worst_on_truth"] > 0
    assert 0 <= data["plants"]["high_frequency_share"]["truth_worst"] <= 1
    drift = data["drift"]
    assert drift["initial_distance_to_theta_star"] > 0
    if drift["threshold_dbar"] is not None:  # bisection bracket brackets the threshold
        lo, hi = drift["bracket"]
        assert lo < hi == drift["threshold_dbar"]
    assert res.arrays["d_mrac"].shape == (100,)
    etas = [row["eta"] for row in data["cross"]["scenario_etas"]]
    assert etas == [2.0, 4.0]  # the scenarios' SMC gains other than smc.eta


def test_cli_bound_for_all_t(short_file: Path, capsys: Any) -> None:
    """--for-all-t: the fixed loop's bound over t >= 0 is above its [0, T] bound and the found."""
    argv = ["worstcase", str(short_file), "--controller", "fixed", "--budget", "4"]
    assert main([*argv, "--for-all-t", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    forever = doc["bound_details"]["for_all_t"]
    assert forever["certified"] and forever["bound"] >= doc["bound"] >= doc["found"]
    assert forever["finite_horizon_s"] >= doc["horizon_s"]
    assert main([*argv, "--json"]) == 0  # not asked: not computed
    assert "for_all_t" not in json.loads(capsys.readouterr().out)["bound_details"]


def test_cli_asking_again_reads_the_verified_certificate(
    short_file: Path, tmp_path: Path, capsys: Any, monkeypatch: Any
) -> None:
    from workbench.worstcase.certify import dispatch

    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("WORKBENCH_CACHE_MAX_MB", raising=False)
    argv = ["worstcase", str(short_file), "--controller", "fixed", "--method", "random"]
    argv += ["--budget", "2", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["bound"] is not None and first["bound"] >= first["found"]
    assert len(list((tmp_path / "cache" / "certificates").iterdir())) == 1

    def no_second_proof(problem: Any, **kw: Any) -> Any:
        raise AssertionError("the certificate was proven again")

    monkeypatch.setattr(dispatch, "certify_bound", no_second_proof)
    assert main(argv) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["bound"] == first["bound"]
    assert again["bound_details"] == first["bound_details"]
