"""The HTML report in a real headless Chromium: no console errors, no broken images, fits a phone.

Skips, saying why, only where no Chromium binary exists (``.ci/run`` installs Debian's).
"""

from __future__ import annotations

import pytest

from workbench.report.browser import find_chromium, inspect_page
from workbench.report.context import SECTIONS

pytestmark = [  # a real headless browser on a real report: end-to-end, run with -m slow
    pytest.mark.skipif(
        find_chromium() is None,
        reason="no chromium on PATH (install Debian's `chromium`): browser checks skipped",
    ),
    pytest.mark.slow,
]


@pytest.mark.parametrize(("width", "height"), [(390, 844), (1440, 900)], ids=["phone", "wide"])
def test_report_loads_cleanly(rendered, width: int, height: int) -> None:
    seen = inspect_page(rendered.paths.html, width=width, height=height)
    assert seen.console_errors == []
    assert seen.images > 0 and seen.broken_images == []
    assert seen.sections == [anchor for anchor, _ in SECTIONS]
    assert seen.overflow_px == 0, "the page scrolls sideways; only tables may"


def test_the_probe_sees_errors_and_broken_images(tmp_path) -> None:
    page = tmp_path / "bad.html"
    page.write_text(
        '<!doctype html><title>bad</title><img src="missing.png" alt="gone">'
        '<script>console.error("boom")</script>'
    )
    seen = inspect_page(page, width=800, height=600)
    assert seen.broken_images == ["gone"]
    assert any("boom" in e for e in seen.console_errors)


@pytest.mark.parametrize(
    ("width", "height", "density"), [(390, 844, 2.0), (1440, 900, 1.0)], ids=["phone", "wide"]
)
def test_dense_report_figures_are_sharp(dense_rendered, width: int, height: int, density: float):
    """The light (palette PNG) figures still carry at least *density* image pixels per CSS pixel
    they are shown on: twice at phone width (retina screens), once on a desktop."""
    seen = inspect_page(dense_rendered.paths.html, width=width, height=height)
    assert seen.console_errors == [] and seen.broken_images == []
    assert len(seen.raster) >= 2  # the dense scenario and worst-case figures
    assert seen.raster_density >= density, seen.raster
