"""The certified-bound figures, drawn from a saved ``worstcase_bounds`` result alone."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.figures.bounds import bracket_figure, region_figure

ROWS = {  # JSON order is sorted; the figures restore the controllers' order
    "mrac": {
        "found": 0.05,
        "bound": None,
        "method": None,
        "fraction_of_bound": None,
        "region": [0.01, None, None],
        "region_status": ["certified", "none", "skipped"],
    },
    "fixed": {
        "found": 0.08,
        "bound": 0.1,
        "method": "l1",
        "fraction_of_bound": 0.8,
        "region": [0.02, 0.2, 2.0],
        "region_status": ["certified", "certified", "certified"],
    },
}


def _result(saved: Any) -> Any:
    data = {"controllers": ROWS, "dbar": 1.0, "horizon_s": 4.0, "region_dbar": [0.1, 1.0, 10.0]}
    return saved("worstcase_bounds", data)


def test_bracket_runs_from_found_to_bound_per_controller(
    saved: Any, plain: Any, lines: Any
) -> None:
    fig = bracket_figure(_result(saved))
    plain(fig)
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_yticklabels()] == ["fixed", "mrac"]
    drawn = lines(ax)
    # fixed (row 0): the found point, the bracket, the bound tick; mrac (row 1): found only
    assert [(x.tolist(), y.tolist()) for x, y in drawn] == [
        ([0.08], [0]),
        ([0.08, 0.1], [0, 0]),
        ([0.1], [0]),
        ([0.05], [1]),
    ]
    words = [t.get_text() for t in ax.texts]
    assert words == ["l1, found/bound 80.00 %", "no certified bound"]
    assert ax.get_xlabel() == "peak |y| (V), dbar = 1, T = 4 s"


def test_region_plots_certified_points_and_crosses_where_none(
    saved: Any, plain: Any, lines: Any
) -> None:
    fig = region_figure(_result(saved))
    plain(fig)
    (ax,) = fig.axes
    (fx, fy), (mx, my), (cross_x, _) = lines(ax)
    assert np.array_equal(fx, [0.1, 1.0, 10.0]) and np.array_equal(fy, [0.02, 0.2, 2.0])
    assert np.array_equal(mx, [0.1]) and np.array_equal(my, [0.01])
    assert np.array_equal(cross_x, [1.0])  # "skipped" is left out, "none" is a cross
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["fixed", "mrac", "mrac: not certified"]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_ylabel() == "certified bound on peak |y| (V)"
