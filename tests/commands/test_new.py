"""``workbench new``: writes a study that ``modes``, ``prove`` and ``simulate`` run on."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.commands.cli import main


def _workbench(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONSAFEPATH": "1"}
    return subprocess.run(
        [sys.executable, "-m", "workbench", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
    )


def test_new_writes_a_study_modes_and_prove_run_on(tmp_path: Path) -> None:
    made = _workbench("new", "steel.toml", "--json", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    assert json.loads(made.stdout)["file"] == "steel.toml"
    modes = _workbench("modes", "steel.toml", "--json", cwd=tmp_path)
    assert modes.returncode == 0, modes.stderr
    assert len(json.loads(modes.stdout)["bare"]["hz"]) == 3
    prove = _workbench("prove", "steel.toml", "--json", cwd=tmp_path)
    assert prove.returncode == 0, prove.stderr
    verdicts = {c["verdict"] for c in json.loads(prove.stdout)["claims"]}
    assert verdicts <= {"holds", "fails", "inconclusive"}


@pytest.mark.slow
def test_simulate_runs_on_the_new_study(tmp_path: Path) -> None:
    assert _workbench("new", "steel.toml", cwd=tmp_path).returncode == 0
    run = _workbench("simulate", "steel.toml", "--scenario", "fig2", "--json", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert set(json.loads(run.stdout)["controllers"]) >= {"mrac", "mrac_smc"}


def test_new_refuses_to_overwrite_with_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "study.toml"
    target.write_text("# mine\n")
    assert main(["new", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("workbench: error: FILE must be a new file")
    assert target.read_text() == "# mine\n"
    assert main(["new", str(tmp_path / "x.toml"), "--from", str(tmp_path / "none.toml")]) == 2
    assert "study must be an existing TOML file" in capsys.readouterr().err
    assert not (tmp_path / "x.toml").exists()
