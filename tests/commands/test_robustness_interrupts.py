"""Ctrl-C (SIGINT) during every search method and every long command: exit 130, no traceback.

A search keeps what it found so far and prints it (one JSON document with ``interrupted``);
other commands leave no partial output. The signal is sent from outside, as a terminal does,
while the command computes: as soon as it prints a given progress line on stderr. The
sweep's interruption is tested with the sweep (tests/test_sweep.py).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from workbench.study.model import DEFAULT_STUDY

ROOT = Path(__file__).resolve().parents[2]
HELD = Path(__file__).with_name("held_stderr.py")
RAN_OUT = "held_stderr: the hold ran out without a SIGINT"  # what HELD prints then
pytestmark = [  # real processes interrupted mid-work: end-to-end, run with -m slow (CI does)
    pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals"),
    pytest.mark.slow,
]


@pytest.fixture(scope="module")
def short_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default study with 4 s scenarios and a 2 s worst-case horizon (quick to build)."""
    text = DEFAULT_STUDY.read_text().replace("horizon = 20.0", "horizon = 2.0")
    text = text.replace("duration = 40.0", "duration = 4.0").replace(
        "control_on = 5.0", "control_on = 1.0"
    )
    path = tmp_path_factory.mktemp("study") / "short.toml"
    path.write_text(text)
    return path


def _interrupt(argv: list[str], *, after: str) -> tuple[int, str, str]:
    """Run ``workbench *argv`` and send SIGINT as soon as it prints a stderr line matching
    *after* (an event, never a delay: a warm cache makes every delay too long somewhere). The
    command holds on that line until the signal comes, so a warm cache cannot finish first.

    Fails when the command ends without printing such a line; a command that neither prints
    nor ends is killed after 300 s.
    """
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
    env["WORKBENCH_PROGRESS"] = "1"  # simulate's progress lines, on a pipe too
    proc = subprocess.Popen(  # held on that line (HELD), so the signal never races the work
        [sys.executable, str(HELD), after, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    watchdog = threading.Timer(300, proc.kill)
    watchdog.start()
    seen = []
    try:
        assert proc.stderr is not None
        for line in proc.stderr:
            seen.append(line)
            if re.search(after, line):
                break
        else:
            raise AssertionError(f"no line matching {after!r} on stderr: {''.join(seen)[-2000:]}")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=300)
    finally:
        watchdog.cancel()
        proc.kill()
        proc.wait()
    return proc.returncode, out, "".join(seen) + err


def _clean(err: str) -> None:
    assert "Traceback" not in err and "internal error" not in err, err[-2000:]
    assert RAN_OUT not in err, err[-2000:]  # the signal came while the command was held


@pytest.mark.parametrize("method", ["ocp", "global", "random"])
def test_every_search_method_keeps_what_it_found(short_study: Path, method: str) -> None:
    argv = ["worstcase", str(short_study), "--controller", "mrac_smc", "--method", method]
    code, out, err = _interrupt(
        [*argv, "--budget", "100000", "--json"], after=r"\[worstcase .* [1-9]\d*/100000\]"
    )
    _clean(err)
    assert code == 130
    doc = json.loads(out)  # exactly one JSON document
    assert doc["interrupted"] is True and doc["method"] == method
    assert doc["simulations"] >= 1 and doc["found"] is not None
    # no certificate is started after the Ctrl-C: the bound is absent, with the reason
    assert doc["bound"] is None and doc["fraction_of_bound"] is None
    assert doc["bound_details"]["certified"] is False
    assert "interrupted" in doc["bound_details"]["reason"]


@pytest.mark.parametrize(
    "line", [r"\[simulate fig3 1/12\]", r"\[simulate fig3 6/12\]", r"\[simulate fig3 12/12\]"]
)
def test_an_interrupted_simulation_leaves_no_output(tmp_path: Path, line: str) -> None:
    """Interrupted as its first simulation starts, half-way, and at the last one (the result
    and the figure are written after it)."""
    out_dir = tmp_path / "sim"
    code, out, err = _interrupt(
        ["simulate", "--scenario", "fig3", "--out", str(out_dir)], after=line
    )
    _clean(err)
    assert code == 130 and out == ""
    assert not out_dir.exists() and list(tmp_path.iterdir()) == []


def test_an_interrupted_run_exits_130_and_frees_its_folder(short_study: Path, tmp_path) -> None:
    code, _, err = _interrupt(
        ["run", str(short_study), "--out", str(tmp_path), "--no-pdf"],
        after=r"^\[run \d+/\d+\] .* \.\.\.$",  # a step has started computing
    )
    _clean(err)
    assert code == 130
    results = tmp_path / "paper" / "results"
    hidden = [p.name for p in results.iterdir() if p.name.startswith(".")]
    assert hidden == []  # no temporaries of the steps that were stopped
