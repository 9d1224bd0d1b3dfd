"""The redesign figures: the Pareto front (``design``) and both designs overlaid (``redesign``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.figures.redesign import EVERY, overlay_figure, pareto_figure


def test_pareto_points_certified_and_found_then_chosen_and_paper(
    saved: Any, plain: Any, lines: Any
) -> None:
    data = {
        "pareto": [
            {"control_rms": 0.3, "bound": 0.02, "found": 0.01},
            {"control_rms": 0.2, "bound": None, "found": 0.05},
            {"control_rms": 0.1, "bound": 0.04, "found": 0.03},
        ],
        "chosen": {"control_rms": 0.3, "bound": 0.02, "found": 0.01},
        "paper": {"control_rms": 0.5, "bound": None, "found": 0.07},
        "dbar": 1.0,
        "objective_used": "bound",
    }
    fig = pareto_figure(saved("design", data))
    plain(fig)
    (ax,) = fig.axes
    assert [(x.tolist(), y.tolist()) for x, y in lines(ax)] == [
        ([0.3, 0.1], [0.02, 0.04]),
        ([0.2], [0.05]),
        ([0.3], [0.02]),
        ([0.5], [0.07]),
    ]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [
        "Pareto points (certified bound)",
        "Pareto points (found peak)",
        "chosen (bound)",
        "paper's design (found)",
    ]
    assert ax.get_xlabel() == "control RMS over Figs 2-6 (V)"
    assert ax.get_ylabel() == "worst-case peak of mrac_smc at dbar 1.0 V"
    assert ax.get_title() == "ranked by bound"


def test_overlay_tip_and_control_of_both_designs_per_scenario(
    saved: Any, plain: Any, lines: Any
) -> None:
    t = np.linspace(0.0, 1.0, 1001)
    arrays: dict[str, Any] = {}
    for k, name in enumerate(("fig2", "fig3")):
        arrays[f"{name}_t"] = t
        for which, gain in (("paper", 1.0), ("redesign", 0.5)):
            arrays[f"{name}_tip_{which}"] = gain * np.sin((k + 1) * t) * 1e-3
            arrays[f"{name}_u_{which}"] = gain * np.cos((k + 1) * t)
    data = {"scenarios": {"fig2": {}, "fig3": {}}, "limit_v": 2.0}
    fig = overlay_figure(saved("redesign-scenarios", data, arrays))
    plain(fig)
    assert len(fig.axes) == 4
    grid = np.array(fig.axes).reshape(2, 2)
    for row, name in enumerate(("fig2", "fig3")):
        tip_lines, u_lines = lines(grid[row, 0]), lines(grid[row, 1])
        for k, which in enumerate(("paper", "redesign")):
            assert np.array_equal(tip_lines[k][0], t[::EVERY])
            assert np.array_equal(tip_lines[k][1], arrays[f"{name}_tip_{which}"][::EVERY] * 1e3)
            assert np.array_equal(u_lines[k][1], arrays[f"{name}_u_{which}"][::EVERY])
        assert [y.tolist() for _, y in u_lines[2:]] == [[2.0, 2.0], [-2.0, -2.0]]  # the limit
        assert grid[row, 0].get_ylabel() == f"{name}\ntip (mm)"
        assert grid[row, 1].get_ylabel() == "u (V)"
    assert grid[-1, 0].get_xlabel() == grid[-1, 1].get_xlabel() == "t (s)"
