"""The command line's small cases: bounds on every size option, empty values, warnings on one
line, bare ``workbench``, and errors raised by an interruption. In-process, through ``main``."""

from __future__ import annotations

import os
import signal
import time
import warnings

import pytest

from workbench.commands.cli import main
from workbench.results.record import Result


def _one_error(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("workbench: error: ") and captured.err.count("\n") == 1
    assert "Traceback" not in captured.err
    return captured.err


def test_bare_workbench_prints_usage_on_stderr_and_exits_2(capsys) -> None:
    assert main([]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("usage: workbench")
    assert "a COMMAND is required" in captured.err
    with pytest.raises(SystemExit) as info:
        main(["-h"])
    assert info.value.code == 0 and "COMMAND" in capsys.readouterr().out


SWEEP = ["sweep", "--scenario", "fig2", "--param", "scenarios.fig2.eta"]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["modes", "--elements", "10000000"], "--elements must be an integer from 1 to 5000"),
        (["worstcase", "--controller", "fixed", "--budget", "10**9"], "--budget must be"),
        (["worstcase", "--controller", "fixed", "--budget", "1000000000"], "from 1 to 100000"),
        (["worstcase", "--controller", "fixed", "--dbar", "nan"], "--dbar must be a finite"),
        (["worstcase", "--controller", "fixed", "--dbar", "inf"], "--dbar must be a finite"),
        (["worstcase", "--controller", "fixed", "--dbar", "-1"], "--dbar must be a finite"),
        ([*SWEEP, "--values", "1,,2"], "--values must be comma-separated finite numbers"),
        ([*SWEEP, "--values", ""], "--values must be comma-separated finite numbers"),
        ([*SWEEP, "--values", "1,nan"], "--values must be comma-separated finite numbers"),
        ([*SWEEP, "--values", ",".join(["1"] * 1001)], "--values must list at most 1000"),
        ([*SWEEP, "--values", "1", "--seeds", "1000000000"], "--seeds must be an integer from"),
        ([*SWEEP, "--values", "1", "--workers", "100000"], "--workers must be an integer from"),
        (
            [*SWEEP, "--values", ",".join(["1"] * 101), "--param", "smc.lam"]
            + ["--values", ",".join(["2"] * 101)],
            "--values must give at most 10000 grid points, got 101 x 101 = 10201",
        ),
        (["simulate", "--scenario", "fig2", "--out", ""], "--out must be a folder path, got ''"),
        (["worstcase", "--controller", "fixed", "--out", " "], "--out must be a folder path"),
        (["run", "--out", ""], "--out must be a folder path, got ''"),
        (["report", "--out", ""], "--out must be a folder path, got ''"),
        (["export", "--format", "c", "--out", ""], "--out must be a folder path, got ''"),
    ],
)
def test_sizes_and_empty_values_are_refused_at_once(argv, expected, capsys) -> None:
    assert main(argv) == 2  # refused while parsing or checking, before any computation
    assert expected in _one_error(capsys)


def test_a_long_study_name_gives_a_short_message(tmp_path, capsys) -> None:
    from workbench.study.model import DEFAULT_STUDY

    study = tmp_path / "long.toml"
    study.write_text(DEFAULT_STUDY.read_text().replace('name = "paper"', f'name = "{"x" * 10**5}"'))
    assert main(["run", str(study), "--out", str(tmp_path / "r")]) == 2
    err = _one_error(capsys)
    assert "study.name must have at most 64 characters" in err and len(err) < 300


def test_warnings_are_one_line_without_a_source_line(monkeypatch, capsys) -> None:
    import workbench.commands.modes as modes

    def noisy(**kwargs):
        warnings.warn("the mesh is coarse\n  (really)", UserWarning, stacklevel=1)
        return Result.create("modes", {})

    monkeypatch.setattr(modes, "command", noisy)
    monkeypatch.setattr(modes, "format_text", lambda result: "ok")
    assert main(["modes"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "ok\n"
    assert captured.err == "workbench: warning: UserWarning: the mesh is coarse (really)\n"


def test_an_error_raised_by_an_interruption_is_the_interruption(monkeypatch, capsys) -> None:
    """A Ctrl-C caught inside compiled code resurfaces as an unrelated error: exit 130."""
    import workbench.commands.modes as modes

    def wrecked(**kwargs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise SystemError("<built-in function Function_call> returned NULL") from None
        raise AssertionError("no SIGINT arrived")

    monkeypatch.setattr(modes, "command", wrecked)
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN when started in the background by a shell
    assert main(["modes"]) == 130
    err = capsys.readouterr().err
    assert err == "workbench: interrupted; results saved earlier are intact\n"
    assert signal.getsignal(signal.SIGINT) is before  # restored
