"""A dask scheduler that goes away mid-sweep: one line, exit status 2, the finished points kept.

The scheduler is a real :class:`distributed.LocalCluster` in a child process; the test kills
that process the moment the first point has reached the client (an event, not a delay), while
the other points are held in their workers until then.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from workbench.commands.cli import main
from workbench.pipeline import sweeps
from workbench.runtime import executors
from workbench.study.model import DEFAULT_STUDY, load_study

pytest.importorskip("distributed")

CLUSTER = r"""
import logging, sys, time
from distributed import LocalCluster

if __name__ == "__main__":
    cluster = LocalCluster(
        n_workers=1, threads_per_worker=3, processes=True, dashboard_address=None,
        protocol="tcp://", silence_logs=logging.CRITICAL,
    )
    print(cluster.scheduler_address, flush=True)
    time.sleep(600)
"""

FIRST = 0.0  # the eta of the point that is let through

# The sweep's task, but every point except the first waits (it is never released). A module of
# its own, importable by the workers and the parent alike.
GATE = r"""
import time

from workbench.pipeline.sweeps import evaluate_point


def gate(task):
    if task["overrides"]["scenarios.fig4.eta"] != 0.0:
        time.sleep(600)  # the scheduler is gone long before
    return evaluate_point(task)
"""


def _short_study(tmp_path: Path) -> Path:
    text = DEFAULT_STUDY.read_text()
    text = text.replace("duration = 40.0", "duration = 0.5").replace(
        "control_on = 5.0", "control_on = 0.2"
    )
    path = tmp_path / "short.toml"
    path.write_text(text.replace("jit = true", "jit = false"))
    return path


def test_a_scheduler_lost_mid_sweep_is_one_line_exit_2_and_keeps_the_finished_point(
    tmp_path, monkeypatch, capfd, caplog
) -> None:
    (tmp_path / "sweep_gate.py").write_text(GATE)
    monkeypatch.syspath_prepend(str(tmp_path))
    from sweep_gate import gate  # type: ignore[import-not-found]

    script = tmp_path / "cluster.py"
    script.write_text(CLUSTER)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    child = subprocess.Popen(
        [sys.executable, str(script)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=tmp_path,
    )
    try:
        assert child.stdout is not None
        address = child.stdout.readline().strip()
        assert address.startswith("tcp://"), address
        real = executors.run_tasks
        seen: list[int] = []

        def run_tasks(fn, tasks, **options):
            def lose_the_scheduler(index, value):
                seen.append(index)
                if len(seen) == 1:
                    child.kill()
                    child.wait(timeout=60)

            assert fn is sweeps.evaluate_point
            return real(gate, tasks, on_result=lose_the_scheduler, **options)

        monkeypatch.setattr(sweeps, "run_tasks", run_tasks)
        study = _short_study(tmp_path)
        argv = ["sweep", str(study), "--param", "scenarios.fig4.eta", "--values", "0,1,2"]
        argv += ["--scenario", "fig4", "--executor", "dask", "--scheduler", address, "--json"]
        start = time.monotonic()
        status = main(argv)
        assert time.monotonic() - start < 300  # a hang guard, not a timing test
        out, err = capfd.readouterr()
    finally:
        child.kill()
        child.wait(timeout=60)
    assert status == 2, err
    lines = [line for line in err.splitlines() if not line.startswith("[sweep ")]  # progress
    assert len(lines) == 1 and lines[0].startswith("workbench: error: "), err
    assert f"--scheduler {address} must stay reachable" in err
    assert "lost after 1 of 3 tasks" in err and "Traceback" not in err
    assert [r for r in caplog.records if r.name.startswith("distributed")] == []  # no log noise
    data = json.loads(out)
    assert data["complete"] is False and data["lost"] and data["tasks_done"] == 1
    assert [p["status"] for p in data["points"]] == ["done", "missing", "missing"]
    first = data["points"][0]
    assert first["params"] == {"scenarios.fig4.eta": FIRST}
    task = {
        "study": load_study(study),
        "overrides": {"scenarios.fig4.eta": FIRST},
        "scenario": "fig4",
        "worstcase": False,
    }
    assert first["metrics"] == sweeps.evaluate_point(task)["metrics"]  # computed here, alike
    assert all(p["metrics"] is None for p in data["points"][1:])
