"""``workbench design`` ranks by the certified bound beyond the Pareto points: every candidate
whose found peak (a lower bound) does not exceed the best certified bound is certified, in
order of found peak; the others are discarded, which is sound because each certified bound is
at least its design's found peak."""

from __future__ import annotations

from typing import Any

import pytest

from workbench.design import retune as retune_mod
from workbench.design.search import Mode

RATIO = 1.05  # the fake certifier's bound over the found peak


def fake_certify(task: tuple[Any, dict[str, float] | None, bool]) -> dict[str, Any]:
    _, values, _ = task
    found = 1.0 if values is None else values["found_here"]
    bound = None if values is not None and values.get("fails") else RATIO * found
    cert = {"bound": bound, "certified": bound is not None, "reason": None}
    return {"certificate": cert, "found": None, "found_method": None}


def rec(found: float, **extra: float) -> dict[str, Any]:
    return {"parameters": {"found_here": found, **extra}, "found": found, "bound": None}


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(retune_mod, "certify_task", fake_certify)


def test_every_candidate_that_can_still_win_is_certified(fake: None) -> None:
    final = [rec(3.0)]
    feasible = [rec(f) for f in (5.0, 1.2, 4.0, 3.0, 2.0, 3.1)]
    paper = rec(9.0)
    mode = Mode("certified_peak", None)
    got = retune_mod.rank_by_bound(None, paper, final, feasible, mode, {"workers": 2})  # type: ignore[arg-type]
    extra = got["extra"]
    # found 1.2 and 2.0 are certified first (batch of 2); then the best bound is 1.26, so
    # 3.1, 4.0 and 5.0 cannot win and are not certified
    assert [r["found"] for r in extra] == [1.2, 2.0]
    assert [r["bound"] for r in extra] == pytest.approx([1.26, 2.1], rel=1e-15)
    s = got["summary"]
    assert (s["extra_certified"], s["discarded"], s["unranked"]) == (2, 3, 0)
    assert s["best_bound"] == pytest.approx(1.26, rel=1e-15)
    assert final[0]["bound"] == pytest.approx(3.15, rel=1e-15)
    # soundness of every discard: its found peak is above a certified bound of another design
    left = [r for r in feasible if r["bound"] is None and r["parameters"] != final[0]["parameters"]]
    assert left and all(r["found"] > s["best_bound"] for r in left)


def test_the_extra_budget_is_a_count_and_the_rest_is_unranked(
    fake: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(retune_mod, "RANK_EXTRA", 3)
    final = [rec(10.0)]
    feasible = [rec(f, fails=1) for f in (1.0, 2.0, 3.0, 4.0, 5.0, 11.0)]
    got = retune_mod.rank_by_bound(
        None,
        rec(9.0),
        final,
        feasible,
        Mode("certified_peak", None),
        {},  # type: ignore[arg-type]
    )
    s = got["summary"]
    # no candidate certifies (fails), so nothing beats 10.5: three are tried, the next two left
    # unranked, the found peak 11 above 10.5 discarded
    assert (s["extra_certified"], s["unranked"], s["discarded"]) == (3, 2, 1)
    assert all(r["bound"] is None for r in got["extra"])


def test_no_certificate_at_all_ranks_by_the_found_peak(fake: None) -> None:
    final = [rec(1.0, fails=1)]
    got = retune_mod.rank_by_bound(
        None,
        rec(9.0),
        final,
        [rec(2.0)],
        Mode("certified_peak", None),
        {},  # type: ignore[arg-type]
    )
    assert got["extra"] == [] and got["summary"]["by"].startswith("found peak")
