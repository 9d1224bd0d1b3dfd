"""The solver-threads benchmark on a short horizon: one and two threads give the same
certified bound, bit for bit, each in a fresh process (the time is not asserted)."""

from __future__ import annotations

import pytest

from workbench.bench.registry import BENCHMARKS
from workbench.bench.threads import solver_threads


@pytest.mark.slow  # two fresh processes (13 s); tests/test_reproducibility.py checks the bits too
def test_one_and_two_threads_certify_the_same_bound_in_fresh_processes() -> None:
    assert BENCHMARKS["solver_threads"] == "workbench.bench.threads:solver_threads"
    got = solver_threads(
        (("mrac_smc", "design", 1.0, 1),), {"worstcase.horizon": 2.0, "worstcase.grid": 0.01}
    )
    row = got["cases"]["mrac_smc_design_dbar1"]
    assert row["certified"] and row["identical"] and got["all_identical"]
    assert row["bound"] is not None and 0.0 < row["bound"] < 1.0
    assert got["ratio"] == row["one_thread_s"] / row["two_threads_s"]
