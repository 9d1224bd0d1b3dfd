"""The scenario figure (Figs 2-6), drawn from a saved ``simulate`` result alone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import workbench.figures.scenario as scenario
from workbench.figures.scenario import TITLES, scenario_figure


def test_one_row_per_controller_one_column_per_plant(
    saved: Any, plain: Any, lines: Any, caught: Any, tmp_path: Path
) -> None:
    figures = caught(scenario)
    t = np.linspace(0.0, 2.0, 201)
    controllers = ["mrac", "fixed"]  # saved JSON sorts keys; the paper's order is restored
    tips = {c: np.sin((k + 1) * t) * 1e-3 for k, c in enumerate(controllers)}
    metrics = {c: {"diverged": False, "rms_after_on": 2e-4} for c in controllers}
    plants = {
        which: {"controllers": metrics, "setup": {"controller": {"control_on_s": 0.5}}}
        for which in ("design", "truth")
    }
    arrays = {"t": t, "truth_t": t[:101]}
    for c in controllers:
        arrays[f"tip_{c}"] = tips[c]
        arrays[f"truth_tip_{c}"] = -tips[c][:101]
    result = saved(
        "simulate",
        {"scenario": "fig2", "description": "steady", "plant": "design", "plants": plants},
        arrays,
    )
    paths = scenario_figure(result, tmp_path)
    assert [p.name for p in paths] == ["fig2.png", "fig2.svg"]
    assert all(p.stat().st_size > 1000 for p in paths)
    (fig,) = figures
    plain(fig)
    assert len(fig.axes) == 4
    grid = np.array(fig.axes).reshape(2, 2)  # rows: fixed, mrac; columns: design, truth
    for i, c in enumerate(["fixed", "mrac"]):
        for j, (time, tip) in enumerate(((t, tips[c] * 1e3), (t[:101], -tips[c][:101] * 1e3))):
            ax = grid[i, j]
            (x, y), (on_x, _) = lines(ax)
            assert np.array_equal(x, time) and np.array_equal(y, tip)  # short: not thinned
            assert np.array_equal(on_x, [0.5, 0.5])  # the instant the control switches on
            assert ax.get_title(loc="left") == f"{TITLES[c]}: rms after on 0.2 mm"
        assert grid[i, 0].get_ylabel() == "tip (mm)"
    assert grid[-1, 0].get_xlabel() == grid[-1, 1].get_xlabel() == "time (s)"
    assert fig.get_suptitle() == "fig2: steady"


def _dense(saved: Any, seconds: float = 40.0) -> Any:
    """A 40 s, 1 kHz scenario of the six controllers on two plants (decaying chirps)."""
    from workbench.control.loop import CONTROLLERS

    t = np.arange(int(seconds * 1000) + 1) * 1e-3
    metrics = {c: {"diverged": False, "rms_after_on": 1e-4} for c in CONTROLLERS}
    plants = {
        which: {"controllers": metrics, "setup": {"controller": {"control_on_s": 1.0}}}
        for which in ("design", "truth")
    }
    arrays: dict[str, Any] = {"t": t, "truth_t": t}
    for k, c in enumerate(CONTROLLERS):
        tip = np.exp(-0.05 * (k + 1) * t) * np.sin(2 * np.pi * (5 + 0.5 * t) * t) * 1e-3
        arrays[f"tip_{c}"], arrays[f"truth_tip_{c}"] = tip, 0.9 * tip
    data = {"scenario": "fig6", "description": "chirp", "plant": "design", "plants": plants}
    return saved("simulate", data, arrays)


def test_the_report_draws_a_dense_scenario_as_png_alone_as_its_svg_is_never_kept(
    saved: Any, tmp_path: Path
) -> None:
    import matplotlib

    from workbench.report import figures

    result = _dense(saved)
    with matplotlib.rc_context(figures.SVG_RC):
        both = scenario_figure(result, tmp_path / "both")
        png = scenario_figure(result, tmp_path / "png", formats=("png",))
    assert [p.name for p in both] == ["fig6.png", "fig6.svg"] and [p.name for p in png] == [
        "fig6.png"
    ]
    # the SVG the PNG-only drawing skips is far above the limit: _choose takes the PNG either way
    svg = figures.compact_svg(both[1].read_bytes())
    assert len(svg) > 2 * figures.SVG_LIMIT
    assert figures._pick(both) == figures._pick(png)  # same bytes embedded, same format
    assert figures.DRAWN_AS["scenario_figure"] == "png"


def test_the_report_asks_the_scenario_function_for_the_png_alone(
    saved: Any, tmp_path: Path, monkeypatch: Any
) -> None:
    """Through :func:`figures.for_result`, as the report and the run's workers draw it: the
    function that writes its own files is called with the format of ``DRAWN_AS``."""
    from workbench.report import figures
    from workbench.results.store import ReportPaths

    asked: list[Any] = []
    real = scenario.scenario_figure

    def spy(result: Any, folder: Path, formats: tuple[str, ...] = ("png", "svg")) -> Any:
        asked.append(formats)
        return real(result, folder, formats)

    spy.__name__ = "scenario_figure"
    monkeypatch.setattr(scenario, "scenario_figure", spy)
    paths = ReportPaths(tmp_path / "study")
    got = figures.for_result(paths, step="simulate-fig6", result=_dense(saved, 2.0), digest="d1")
    assert isinstance(got, figures.Embedded) and got.uri.startswith("data:image/png")
    assert asked == [("png",)]
    assert [p.suffix for p in paths.figures.iterdir()] == [".png"]


def test_unknown_figure_formats_are_refused(saved: Any, tmp_path: Path) -> None:
    import pytest

    from workbench.errors import ParameterError

    with pytest.raises(ParameterError, match="formats must be a non-empty subset"):
        scenario_figure(_dense(saved, 1.0), tmp_path, formats=("pdf",))


def test_titles_placed_at_the_top_give_the_pixels_matplotlib_chooses(
    saved: Any, tmp_path: Path
) -> None:
    """The report draws under ``axes.titley = 1.0`` (no measuring of every axes' ticks to
    place its title): the same PNG and SVG bytes as matplotlib's own placement, on the figure
    with the most titled axes."""
    import matplotlib

    from workbench.report import figures

    result = _dense(saved, 2.0)
    automatic = {k: v for k, v in figures.SVG_RC.items() if k != "axes.titley"}
    assert figures.SVG_RC["axes.titley"] == 1.0
    with matplotlib.rc_context(figures.SVG_RC):
        placed = scenario_figure(result, tmp_path / "placed")
    with matplotlib.rc_context(automatic):
        chosen = scenario_figure(result, tmp_path / "chosen")
    assert [p.read_bytes() for p in placed] == [p.read_bytes() for p in chosen]
