"""A run's worker draws every figure the report takes from its step's result (prerender): the
step's own figure and the further ones the report sections draw of it (``figures.NAMED``), so
rendering only embeds them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from workbench.report import figures
from workbench.results.store import ReportPaths

from .test_bounds import _result


def test_prerender_draws_the_named_figures_the_report_then_embeds(
    saved: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    paths = ReportPaths(tmp_path / "study")
    result = _result(saved)
    assert [name for _, name in figures.NAMED["worstcase_bounds"]] == [
        "bracket_figure",
        "region_figure",
    ]
    figures.prerender(paths, "worstcase-bounds", result, "d1")
    drawn = sorted(p.name.split(".")[1] for p in paths.figures.iterdir())
    assert drawn == ["bounds-bracket_figure", "bounds-region_figure"]

    def no_drawing(*_a: Any, **_k: Any) -> Any:
        raise AssertionError("a prerendered figure was drawn again")

    monkeypatch.setattr(figures, "_call", no_drawing)
    for module, name in figures.NAMED["worstcase_bounds"]:
        got = figures.named(
            paths, module=module, name=name, step="worstcase-bounds", result=result, digest="d1"
        )
        assert isinstance(got, figures.Embedded) and got.uri.startswith("data:image/")
    # another digest (the result changed): drawn afresh, not the stale file
    got = figures.named(
        paths,
        module="bounds",
        name="bracket_figure",
        step="worstcase-bounds",
        result=result,
        digest="d2",
    )
    assert isinstance(got, figures.Missing) and "a prerendered figure was drawn again" in got.reason


def test_every_named_figure_module_has_its_drawing_function() -> None:
    import importlib

    for kind, entries in figures.NAMED.items():
        for module, name in entries:
            got = getattr(importlib.import_module(f"workbench.figures.{module}"), name, None)
            assert callable(got), (kind, module, name)
