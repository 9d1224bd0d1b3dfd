"""Progress: a bar with a count and an ETA on a terminal, plain lines in a pipe or with --json."""

from __future__ import annotations

import io
import sys

import pytest

from workbench.runtime import progress as progress_module
from workbench.runtime.progress import Progress, plain_lines


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    now = [100.0]
    monkeypatch.setattr(progress_module.time, "perf_counter", lambda: now[0])
    return now


def test_on_a_terminal_one_bar_is_redrawn_with_count_share_and_eta(
    monkeypatch: pytest.MonkeyPatch, clock: list[float]
) -> None:
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    with Progress("design", total=4) as p:
        clock[0] += 10.0
        p.step("candidate 1")
        assert p.line().startswith("[design 1/4] ######------------------  25% 0:10 elapsed")
        assert p.line().endswith("ETA 0:30")  # 10 s per step, 3 steps left
        clock[0] += 10.0
        p.step("a finished step", force=True)
        clock[0] += 20.0
        p.step(advance=2)
    text = err.getvalue()
    assert text.count("\r\x1b[K") >= 3 and "ETA 0:30" in text
    assert "[design] a finished step\n" in text  # forced messages stay above the bar
    assert text.endswith("[design] done in 40.0 s\n" + p.line() + "\n")


def test_in_a_pipe_every_update_is_a_plain_line(
    monkeypatch: pytest.MonkeyPatch, clock: list[float]
) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with Progress("run", total=2) as p:
        clock[0] += 1.0
        p.step("modes: computed", force=True)
        clock[0] += 1.0
        p.step("prove: computed", force=True)
    assert err.getvalue().splitlines() == [
        "[run 1/2] modes: computed",
        "[run 2/2] prove: computed",
        "[run 2/2] done in 2.0 s",
    ]
    assert "\r" not in err.getvalue()


def test_plain_lines_wins_over_a_terminal(
    monkeypatch: pytest.MonkeyPatch, clock: list[float]
) -> None:
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    with plain_lines(True), Progress("search", total=3) as p:
        p.step("start 1", force=True)
    assert err.getvalue().splitlines() == ["[search 1/3] start 1", "[search 1/3] done in 0.0 s"]
    with plain_lines(False):
        assert Progress("search", total=3).bar


def test_without_a_total_no_bar_is_drawn(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert not Progress("count").bar


def test_a_bar_stopped_before_its_total_ends_its_line(
    monkeypatch: pytest.MonkeyPatch, clock: list[float]
) -> None:
    err = _Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    with Progress("worstcase", total=200) as p:
        clock[0] += 1.0
        p.step(advance=8)
    assert err.getvalue().endswith("\n") and "[worstcase] done in 1.0 s\n" in err.getvalue()
