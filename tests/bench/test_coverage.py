"""The certified-coverage benchmark's sampling and summary (the benchmark itself is not timed)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.bench.coverage import design_points, summarise
from workbench.design.space import bounds, free
from workbench.study.model import load_study


def test_design_points_are_a_latin_hypercube_over_the_ranges() -> None:
    study = load_study()
    n = 16
    points = design_points(study, n, seed=0)
    assert points == design_points(study, n, seed=0)  # seeded
    for name, (lo, hi) in zip(free(study), bounds(study), strict=True):
        values = np.array([p[name] for p in points])
        assert np.all((values >= lo) & (values <= hi))
        # one point in each of the n strata of the range (values are rounded to 4 digits)
        strata = np.floor((values - lo) / (hi - lo) * n).clip(0, n - 1)
        assert sorted(strata) == list(range(n))


def test_summary_counts_and_ratios() -> None:
    rec = {"parameters": {}, "method": "m", "search_s": 1.0}
    points = [
        {
            **rec,
            "found": 0.9,
            "bound": 1.0,
            "certified": True,
            "reason": None,
            "certificate_s": 2.0,
        },
        {
            **rec,
            "found": 0.5,
            "bound": 1.0,
            "certified": True,
            "reason": None,
            "certificate_s": 4.0,
        },
        {
            **rec,
            "found": 0.3,
            "bound": None,
            "certified": False,
            "reason": "x",
            "certificate_s": 9.0,
        },
        None,  # interrupted before it finished
    ]
    s = summarise(points)
    assert (s["designs"], s["finished"], s["certified"]) == (4, 3, 2)
    assert s["certified_fraction"] == pytest.approx(0.5)
    assert s["found_over_bound"] == {"median": pytest.approx(0.7), "worst": pytest.approx(0.5)}
    assert s["seconds_per_certificate"] == pytest.approx(4.0)
    assert s["uncertified"] == [{"parameters": {}, "reason": "x"}]
