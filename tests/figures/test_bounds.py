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
    assert ax.get_ylabel() == "peak |y| (V): certified bound, found"


def test_region_draws_the_found_worst_and_the_falsified_edge(
    saved: Any, plain: Any, lines: Any
) -> None:
    rows = {
        "mrac": {
            **ROWS["mrac"],
            "region_found": [0.009, 0.09, None],
            "diverged_dbar": 10.0,
        },
        "fixed": {**ROWS["fixed"], "region_found": [0.016, 0.16, 1.6], "diverged_dbar": None},
    }
    data = {"controllers": rows, "dbar": 1.0, "horizon_s": 4.0, "region_dbar": [0.1, 1.0, 10.0]}
    fig = region_figure(saved("worstcase_bounds", data))
    plain(fig)
    (ax,) = fig.axes
    drawn = lines(ax)
    (fx, fy), (ffx, ffy), (mx, my), (mfx, mfy), (edge_x, edge_y), (cross_x, _) = drawn
    assert np.array_equal(fy, [0.02, 0.2, 2.0]) and np.array_equal(ffy, [0.016, 0.16, 1.6])
    assert np.all(ffy <= fy)  # the found worst lies below the certified bound
    assert np.array_equal(mfx, [0.1, 1.0]) and np.array_equal(mfy, [0.009, 0.09])
    assert np.array_equal(cross_x, [1.0]) and np.array_equal(edge_x, [10.0])
    assert edge_y[0] < min(my)  # on the axis, below every plotted value
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [
        "fixed",
        "fixed: found",
        "mrac",
        "mrac: found",
        "mrac: diverges",
        "mrac: not certified",
    ]
