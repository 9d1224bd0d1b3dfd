"""``workbench design`` ranks by the certified bound: the Pareto points and every other feasible
candidate are certified in order of found peak while their found peak (a lower bound) does not
exceed the best certified bound; the others are discarded, which is sound because each
certified bound is at least its design's found peak."""

from __future__ import annotations

from typing import Any

import pytest

from workbench.design import ranking as ranking_mod
from workbench.design.search import Mode

RATIO = 1.05  # the fake certifier's bound over the found peak
CERTIFIED_PEAK = Mode("certified_peak", None)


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
    monkeypatch.setattr(ranking_mod, "certify_task", fake_certify)


def rank(final: list, feasible: list, mode: Mode = CERTIFIED_PEAK) -> dict[str, Any]:
    paper = rec(9.0)
    got = ranking_mod.rank_by_bound(None, paper, final, feasible, mode, {"workers": 2})  # type: ignore[arg-type]
    assert paper["bound"] == pytest.approx(RATIO * 1.0, rel=1e-15)  # the input design: always
    return got


def test_every_candidate_that_can_still_win_is_certified(fake: None) -> None:
    final = [rec(3.0), rec(2.0)]  # Pareto points
    feasible = [rec(f) for f in (5.0, 1.2, 4.0, 3.0, 2.0, 3.1, 2.1)]
    got = rank(final, feasible)
    # found 1.2 and 2.0 are certified first (a batch of two); the best bound is then 1.26, so
    # 2.1, 3.0 (a Pareto point), 3.1, 4.0 and 5.0 cannot win and are not certified
    assert [r["found"] for r in got["extra"]] == [1.2]
    assert got["extra"][0]["bound"] == pytest.approx(1.26, rel=1e-15)
    assert final[1]["bound"] == pytest.approx(2.1, rel=1e-15)
    s = got["summary"]
    assert (s["tried"], s["certified"], s["extra_certified"]) == (2, 2, 1)
    assert (s["discarded"], s["unranked"]) == (5, 0)
    assert s["best_bound"] == pytest.approx(1.26, rel=1e-15)
    dropped = final[0]
    assert dropped["bound"] is None and "cannot be the best" in dropped["bound_details"]["reason"]
    # soundness of every discard: its found peak is above a certified bound of another design
    left = [r for r in [*final, *feasible] if r["bound"] is None]
    assert left and all(r["found"] > s["best_bound"] for r in left)


def test_the_budget_is_a_count_and_the_rest_is_unranked(
    fake: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(ranking_mod, "RANK_MAX", 3)
    final = [rec(10.0)]
    feasible = [rec(f, fails=1) for f in (1.0, 2.0, 3.0, 4.0, 5.0)]
    got = rank(final, feasible)
    s = got["summary"]
    # the candidates with smaller found peaks do not certify (fails): three are tried, the
    # other three (10.0, the Pareto point, among them) are left unranked
    assert (s["tried"], s["certified"], s["unranked"], s["discarded"]) == (3, 0, 3, 0)
    assert final[0]["bound"] is None and "budget of 3" in final[0]["bound_details"]["reason"]


def test_control_rms_certifies_the_pareto_points_as_they_are(fake: None) -> None:
    final = [rec(3.0), rec(1.0)]
    got = rank(final, [rec(0.5)], Mode("control_rms", 4.0))
    assert got["extra"] == [] and [r["bound"] for r in final] == pytest.approx([3.15, 1.05])
