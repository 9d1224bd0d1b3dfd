"""The CLI: user errors are one line on stderr with exit status 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from workbench.commands.cli import main


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["modes", "no/such/study.toml"], "study must be an existing TOML file"),
        (["modes", "--elements", "0"], "--elements must be an integer from 1 to 5000, got 0"),
        (["modes", "--elements", "x"], "--elements must be an integer from 1 to 5000, got 'x'"),
        (["worstcase", "--controller", "pid"], "--controller must be one of"),
        (["export", "--format", "xls", "--out", "x"], "--format must be one of"),
        (["frobnicate"], "invalid choice"),
        (["bench", "--only", "nope"], "--only must be one of"),
    ],
)
def test_user_errors_exit_2_with_one_line(argv, expected, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_study_file_from_a_real_process(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (__import__("workbench.study.model").study.model.DEFAULT_STUDY)
        .read_text()
        .replace("elements = 6", "elements = -3")
    )
    proc = subprocess.run(
        [sys.executable, "-m", "workbench", "modes", str(bad), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip() == (
        "workbench: error: beam.elements must be an integer >= 1, got -3"
    )


def test_drift_from_reaches_the_worstcase_problem(monkeypatch, capsys) -> None:
    """--drift-from is passed through unchanged; a bad value is a one-line error."""
    import workbench.commands.worstcase as search
    from workbench.results.record import Result

    seen: dict = {}

    def fake(**kw):
        seen.update(kw)
        return Result.create("worstcase", {"interrupted": True})

    monkeypatch.setattr(search, "command", fake)
    argv = ["worstcase", "--controller", "mrac", "--objective", "drift", "--json"]
    assert main([*argv, "--drift-from", "theta0"]) == 130  # an interrupted result
    assert seen["drift_from"] == "theta0" and seen["objective"] == "drift"
    capsys.readouterr()
    assert main([*argv, "--drift-from", "zero"]) == 2
    assert "--drift-from must be one of theta_star, theta0, got 'zero'" in capsys.readouterr().err


def test_library_errors_name_the_argument_and_the_cli_its_option(capsys) -> None:
    import pickle

    from workbench.bench.registry import run_benchmark
    from workbench.errors import ParameterError

    with pytest.raises(ParameterError, match="^only must be one of") as raised:
        run_benchmark("nope")
    assert raised.value.parameter == "only"
    copy = pickle.loads(pickle.dumps(raised.value))  # crosses worker processes intact
    assert copy.parameter == "only" and str(copy) == str(raised.value)
    assert main(["bench", "--only", "nope"]) == 2
    assert capsys.readouterr().err.startswith("workbench: error: --only must be one of")
