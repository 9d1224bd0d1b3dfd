"""The solver-threads benchmark's bookkeeping, with the certificate processes stood in for:
medians over the pairs, the ratio, and a bound that differs between runs (or one not certified)
reported as such. That one and two threads give the same bits in fresh processes is asserted on
real certificates by tests/test_reproducibility.py and by the batch test of
tests/worstcase/certify/adaptive/test_search.py."""

from __future__ import annotations

from typing import Any

import pytest

from workbench.bench import threads as bench
from workbench.bench.registry import BENCHMARKS


def _fake(times: dict[int, list[float]], bounds: dict[int, list[str]]) -> Any:
    calls: list[tuple[int, dict[str, Any]]] = []

    def certify(case: Any, threads: int, overrides: dict[str, Any]) -> dict[str, Any]:
        calls.append((threads, overrides))
        k = sum(1 for t, _ in calls if t == threads) - 1
        return {"seconds": times[threads][k], "bound": bounds[threads][k], "certified": True}

    return certify, calls


def test_medians_ratio_and_identical_bounds(monkeypatch: pytest.MonkeyPatch) -> None:
    assert BENCHMARKS["solver_threads"] == "workbench.bench.threads:solver_threads"
    b = (0.171).hex()
    certify, calls = _fake({1: [15.0, 14.0, 18.0], 2: [10.0, 9.0, 11.5]}, {1: [b] * 3, 2: [b] * 3})
    monkeypatch.setattr(bench, "_certify", certify)
    got = bench.solver_threads((("mrac_smc", "design", 1.0, 3),), {"worstcase.horizon": 2.0})
    row = got["cases"]["mrac_smc_design_dbar1"]
    assert [t for t, _ in calls] == [1, 2, 1, 2, 1, 2]  # in turn, one pair at a time
    assert all(o == {"worstcase.horizon": 2.0} for _, o in calls)
    assert (row["one_thread_s"], row["two_threads_s"], row["runs"]) == (15.0, 10.0, 3)
    assert row["ratio"] == pytest.approx(1.5) and got["ratio"] == pytest.approx(1.5)
    assert row["bound"] == 0.171 and row["identical"] and row["certified"] and got["all_identical"]
    assert (got["workbench_s"], got["peer_s"]) == (10.0, 15.0)


def test_a_bound_that_differs_between_thread_counts_is_not_identical(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    a, b = (0.171).hex(), (0.17100000000000004).hex()
    certify, _ = _fake({1: [15.0], 2: [10.0]}, {1: [a], 2: [b]})
    monkeypatch.setattr(bench, "_certify", certify)
    got = bench.solver_threads((("mrac_smc", "design", 1.0, 1),))
    assert not got["cases"]["mrac_smc_design_dbar1"]["identical"] and not got["all_identical"]
