"""Figures drawn in one format only (``figures.DRAWN_AS``): the format the choice between both
keeps, the same bytes, and one drawing instead of two; an SVG too large is still drawn as PNG."""

from __future__ import annotations

import importlib
from typing import Any

import pytest
from matplotlib.figure import Figure

from workbench.figures.bounds import bracket_figure
from workbench.figures.worstcase import worstcase_figure
from workbench.report import figures

from .test_bounds import _result as bounds_result
from .test_worstcase import _result as worstcase_result


def _counted(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The formats every Figure.savefig is called with, in order."""
    formats: list[str] = []
    real = Figure.savefig

    def savefig(self: Figure, fname: Any, **kwargs: Any) -> Any:
        formats.append(kwargs["format"])
        return real(self, fname, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return formats


def test_every_function_drawn_in_one_format_exists_and_names_svg_or_png() -> None:
    modules = {"mode_shapes_figure": "modes", "pareto_figure": "redesign"}
    modules |= {"overlay_figure": "redesign", "sweep_figure": "sweep"}
    modules |= {"bracket_figure": "bounds", "region_figure": "bounds"}
    modules |= {"worstcase_figure": "worstcase", "scenario_figure": "scenario"}
    assert set(figures.DRAWN_AS) == set(modules)
    for name, fmt in figures.DRAWN_AS.items():
        func = getattr(importlib.import_module(f"workbench.figures.{modules[name]}"), name)
        assert callable(func) and fmt in ("svg", "png")


def test_line_art_drawn_as_svg_alone_is_what_both_drawings_would_keep(
    saved: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib

    assert figures.DRAWN_AS["bracket_figure"] == "svg"
    with matplotlib.rc_context(figures.SVG_RC):
        both = figures._render(bracket_figure(bounds_result(saved)))
        formats = _counted(monkeypatch)
        alone = figures._render(bracket_figure(bounds_result(saved)), "svg")
    assert both is not None and both[1] == "svg"
    assert alone == both  # the same bytes
    assert formats == ["svg"]


def test_an_svg_above_the_limit_is_drawn_as_png_too_and_the_png_kept(
    saved: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib

    monkeypatch.setattr(figures, "SVG_LIMIT", 1000)  # every SVG is above it
    with matplotlib.rc_context(figures.SVG_RC):
        formats = _counted(monkeypatch)
        got = figures._render(bracket_figure(bounds_result(saved)), "svg")
    assert formats == ["svg", "png"]
    assert got is not None and got[1] == "png"


def test_dense_traces_drawn_as_png_alone_give_the_png_of_both_drawings(
    saved: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The PNG alone is the one drawn after the SVG, byte for byte (compressed the same)."""
    import io

    import matplotlib

    assert figures.DRAWN_AS["worstcase_figure"] == "png"
    result = worstcase_result(saved, 400, cvodes=True)
    with matplotlib.rc_context(figures.SVG_RC):
        fig = worstcase_figure(result)
        fig.savefig(io.BytesIO(), format="svg", bbox_inches="tight", metadata={"Date": None})
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=150, bbox_inches="tight")
        formats = _counted(monkeypatch)
        alone = figures._render(worstcase_figure(result), "png")
    assert formats == ["png"]
    assert alone == (figures.compress_png(png.getvalue()), "png")


def test_the_report_draws_a_figure_of_drawn_as_once(
    saved: Any, tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Through :func:`figures.named` (as the report and the run's workers draw it): one
    drawing, cached in its format."""
    from workbench.results.store import ReportPaths

    paths = ReportPaths(tmp_path / "study")
    formats = _counted(monkeypatch)
    got = figures.named(
        paths,
        module="bounds",
        name="bracket_figure",
        step="worstcase-bounds",
        result=bounds_result(saved),
        digest="d1",
    )
    assert isinstance(got, figures.Embedded) and got.uri.startswith("data:image/svg+xml")
    assert formats == ["svg"]
    assert [p.suffix for p in paths.figures.iterdir()] == [".svg"]
