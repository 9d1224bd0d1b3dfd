"""The certified-region benchmark's summary: divergence as the report judges it, fractions over
the bounded points, the worst found/bound and the edges (the benchmark itself is not timed)."""

from __future__ import annotations

import pytest

from workbench.bench.region import summarise
from workbench.bench.registry import BENCHMARKS
from workbench.pipeline.brackets import GROWTH


def _point(controller: str, dbar: float, found: float | None, bound: float | None) -> dict:
    return {
        "controller": controller,
        "dbar": dbar,
        "found": found,
        "bound": bound,
        "certified": bound is not None,
        "method": "windowed_excursion" if found is not None else None,
        "reason": None if bound is not None else "diverges",
        "search_s": 1.0,
        "certificate_s": 2.0,
    }


def test_summary_per_controller() -> None:
    points = [
        _point("mrac", 2.0, 0.4, None),  # bounded by the search, not certified
        _point("mrac", 1.0, 0.2, 0.25),
        _point("mrac", 0.5, 0.1, 0.1),
        _point("mrac", 4.0, 0.2 * 4 * GROWTH * 1.01, None),  # grows past GROWTH x linear
        _point("mrac_smc", 1.0, 0.16, 0.2),
        _point("mrac_smc", 3.0, None, None),  # a non-finite peak
        None,  # interrupted before it finished
    ]
    s = summarise(points, own_dbar=1.0)
    mrac, smc = s["mrac"], s["mrac_smc"]
    assert [p["dbar"] for p in mrac["points"]] == [0.5, 1.0, 2.0, 4.0]
    assert [p["diverges"] for p in mrac["points"]] == [False, False, False, True]
    assert (mrac["bounded"], mrac["certified"]) == (3, 2)
    assert mrac["certified_fraction"] == pytest.approx(2 / 3)
    assert mrac["worst_found_over_bound"] == pytest.approx(0.8)
    assert mrac["last_certified_dbar"] == 1.0 and mrac["first_diverging_dbar"] == 4.0
    assert smc["certified_fraction"] == 1.0 and smc["first_diverging_dbar"] == 3.0
    assert smc["points"][0]["found_over_bound"] == pytest.approx(0.8)
    assert points[1] is not None and "diverges" not in points[1]  # the records are not changed


def test_the_benchmark_is_registered() -> None:
    assert BENCHMARKS["certified_region"] == "workbench.bench.region:certified_region"


@pytest.mark.slow
def test_a_point_is_searched_and_certified_above_what_the_search_found() -> None:
    from workbench.bench.region import region_task
    from workbench.study.model import load_study, with_overrides

    study = with_overrides(
        load_study(),
        {
            "worstcase.horizon": 2.5,
            "worstcase.grid": 0.01,
            "worstcase.budget": 6,
            "worstcase.starts": 1,
            "simulation.jit": False,
        },
    )
    got = region_task((study, "mrac", 0.5))
    assert got["controller"] == "mrac" and got["dbar"] == 0.5
    assert got["certified"] and got["reason"] is None, got["reason"]
    assert got["found"] is not None and 0 < got["found"] <= got["bound"]
    assert got["method"] in ("excursion_fixed_point", "windowed_excursion")
