"""The worst-case figure, drawn from a saved ``worstcase`` result alone."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.patches import StepPatch

from workbench.figures.worstcase import worstcase_figure


def _result(saved: Any, cells: int, *, cvodes: bool) -> Any:
    grid = 0.01
    t_cells = np.arange(cells) * grid
    d = np.where(np.arange(cells) % 3 == 0, 1.0, -1.0) * 0.5
    t = np.linspace(0.0, cells * grid, 4 * cells + 1)
    y = 0.2 * np.sin(7 * t)
    arrays = {"t_cells": t_cells, "d_cells": d, "t": t, "y": y, "d_bound_signal": -d}
    if cvodes:
        arrays |= {"t_cvodes": t[::2], "y_cvodes": y[::2]}
    data = {
        "grid_s": grid,
        "method": "ocp",
        "dbar": 0.5,
        "objective": "peak",
        "bound": 0.25,
        "bound_details": {"method": "l1"},
        "controller": "fixed",
        "plant": "design",
        "found": 0.2,
    }
    return saved("worstcase", data, arrays)


def test_the_disturbance_cells_and_the_response_as_saved(
    saved: Any, plain: Any, lines: Any
) -> None:
    result = _result(saved, 50, cvodes=True)
    fig = worstcase_figure(result)
    plain(fig)
    ax_d, ax_y = fig.axes
    analytic, found = (p for p in ax_d.patches if isinstance(p, StepPatch))
    edges = np.append(result.arrays["t_cells"], result.arrays["t_cells"][-1] + 0.01)
    for patch, values in ((analytic, -result.arrays["d_cells"]), (found, result.arrays["d_cells"])):
        data = patch.get_data()
        assert np.array_equal(data.values, values) and np.array_equal(data.edges, edges)
    assert ax_d.get_ylim() == (-1.15 * 0.5, 1.15 * 0.5)
    (rk4_t, rk4_y), (cv_t, cv_y), *limits = lines(ax_y)
    assert np.array_equal(rk4_t, result.arrays["t"]) and np.array_equal(rk4_y, result.arrays["y"])
    assert np.array_equal(cv_t, result.arrays["t_cvodes"])
    assert np.array_equal(cv_y, result.arrays["y_cvodes"])
    assert [y.tolist() for _, y in limits] == [[0.25, 0.25], [-0.25, -0.25]]  # the bound
    assert [t.get_text() for t in ax_y.texts] == ["l1 bound 0.25"]
    labels = [t.get_text() for t in ax_d.get_legend().get_texts()]
    assert labels == ["dbar sign h(T - t)", "worst found (ocp)"]
    assert ax_d.get_ylabel() == "d (V)" and ax_y.get_xlabel() == "t (s)"
    assert fig.get_suptitle() == "fixed (design plant): worst peak 0.2"


def test_thousands_of_cells_are_drawn_as_their_envelope_keeping_the_peak(
    saved: Any, plain: Any, lines: Any
) -> None:
    result = _result(saved, 4000, cvodes=False)
    fig = worstcase_figure(result)
    plain(fig)
    ax_d, _ = fig.axes
    assert not [p for p in ax_d.patches if isinstance(p, StepPatch)]
    (_, analytic), (_, found) = lines(ax_d)
    d = result.arrays["d_cells"]
    assert found.size < d.size and found.max() == d.max() and found.min() == d.min()
    assert set(found.tolist()) <= set(d.tolist()) and np.array_equal(analytic, -found)
