"""The report's weight: SVG text kept as text and coordinates to 0.01 pt, the HTML well under
1.5 MB (dense traces thinned without losing a peak: tests/figures/test_envelope.py)."""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib
import numpy as np
import pytest

from workbench.report import figures
from workbench.results.record import Result
from workbench.results.store import ReportPaths

HTML_LIMIT = 1_500_000
#: What a real ``workbench run`` of the paper's study weighs beyond the dense estimate below: its
#: redesign section, more text, and scenario traces that compress worse than the fakes. Measured
#: on 2026-12-16 (``workbench run`` then ``workbench report``): 1,060,079 bytes against an
#: estimate of 591,271 (1,500,161 against 929,991 with glyph-path SVG text and median-cut
#: palettes).
UNCOUNTED = 500_000
#: Room the estimate keeps under the limit for the report to grow.
MARGIN = 200_000
DENSE_SCENARIOS = ("fig2",)  # as tests/report/conftest.py draws them
DENSE_WORSTCASES = ("fixed",)


def test_palette_png_is_smaller_and_keeps_the_picture() -> None:
    import io

    import matplotlib.pyplot as plt
    from PIL import Image

    fig, ax = plt.subplots(figsize=(6, 3))
    t = np.linspace(0, 40, 40_001)
    ax.plot(t, np.sin(2 * np.pi * 1.6 * t) * np.exp(-0.05 * t), lw=0.7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    original = buf.getvalue()
    small = figures.compress_png(original)
    assert len(small) < 0.6 * len(original)
    a = np.asarray(Image.open(io.BytesIO(original)).convert("RGB"), float)
    b = np.asarray(Image.open(io.BytesIO(small)).convert("RGB"), float)
    assert a.shape == b.shape
    assert np.mean(np.abs(a - b)) < 2.0  # of 255: the same to the eye


def test_palette_png_keeps_every_colour_that_covers_a_marker(tmp_path: Path) -> None:
    """The SPR-region figure's red design star, among 400 green and grey dots, keeps its red (a
    median-cut palette of 32 colours spent its entries on the dots' blends and drew it brown)."""
    from PIL import Image

    from workbench.figures.spr_region import spr_region_figure

    zeta, omega = np.linspace(0.005, 0.2, 20), np.linspace(2.0, 25.0, 20)
    arrays = {
        "spr_region_zeta": zeta,
        "spr_region_omega": omega,
        "spr_region_spr": 1.0 < 2.0 * zeta[:, None] * omega[None, :],
        "spr_region_design": np.array([1.0, 0.04975, 10.05]),
    }
    result = Result.create("prove", {}, study_name="paper", study_hash="0" * 12, arrays=arrays)
    with matplotlib.rc_context(figures.SVG_RC):
        (png,) = [f for f in spr_region_figure(result, tmp_path) if f.suffix == ".png"]
    original = png.read_bytes()
    small = figures.compress_png(original)
    assert len(small) < 0.35 * len(original)
    a = np.asarray(Image.open(io.BytesIO(original)).convert("RGB"), int).reshape(-1, 3)
    b = np.asarray(Image.open(io.BytesIO(small)).convert("RGB"), int).reshape(-1, 3)
    red = np.all(a == (255, 0, 0), axis=1)
    assert red.sum() > 200  # the star on the plot and in the legend
    assert np.abs(b[red] - (255, 0, 0)).max() <= 30
    colours, owner, count = np.unique(a, axis=0, return_inverse=True, return_counts=True)
    for k in np.flatnonzero(count >= 200):  # white, black, the dots', the star's
        assert np.abs(b[owner.ravel() == k] - colours[k]).max() <= 40, colours[k]
    assert np.mean(np.abs(a - b)) < 2.0


def _uri_bytes(path: Path) -> int:
    return 4 * math.ceil(path.stat().st_size / 3)  # base64 of the file


def test_dense_report_html_stays_under_the_limit(dense_rendered) -> None:
    """The rendered HTML plus the figures of a full run it does not draw (four more scenarios
    and one more worst case, each as heavy as one drawn) and what it leaves out
    (:data:`UNCOUNTED`) stays :data:`MARGIN` under 1.5 MB."""
    html = dense_rendered.paths.html.read_text()
    figs = dense_rendered.paths.figures
    (scenario,) = list(figs.glob("simulate-fig2.scenario.*"))
    (worst,) = list(figs.glob("worstcase-fixed.worstcase.*"))
    assert scenario.suffix == ".png" and worst.suffix == ".png"  # dense: raster, palette
    extra = (5 - len(DENSE_SCENARIOS)) * _uri_bytes(scenario)
    extra += (2 - len(DENSE_WORSTCASES)) * _uri_bytes(worst)
    size = len(html.encode()) + extra
    assert size + UNCOUNTED <= HTML_LIMIT - MARGIN, f"{size / 1e6:.3f} MB"
    uris = re.findall(r'src="data:image/(?:png|svg\+xml);base64,', html)
    # modes, SPR region, two bound figures, the sweep, and the dense scenarios and worst cases
    assert len(uris) == 5 + len(DENSE_SCENARIOS) + len(DENSE_WORSTCASES)
    assert 'src="http' not in html and 'src="file' not in html


SVG = "{http://www.w3.org/2000/svg}"
BRACKET_LABELS = ("no certified bound", "validated-l1, found/bound 99.97 %", "mrac_smc")


def _bounds_result() -> Result:
    """A ``worstcase_bounds`` result: two controllers, one certified and one not."""

    def row(found: float, bound: float | None) -> dict:
        return {
            "found": found,
            "bound": bound,
            "method": "validated-l1" if bound else "adaptive",
            "fraction_of_bound": found / bound if bound else None,
        }

    data = {
        "controllers": {"fixed": row(0.21627, 0.21634), "mrac_smc": row(0.16624, None)},
        "dbar": 1.0,
        "horizon_s": 20.0,
    }
    return Result.create("worstcase_bounds", data, study_name="paper", study_hash="0" * 12)


@pytest.fixture(scope="module")
def bracket_svg(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """The bracket figure as the report embeds it (drawn and encoded by its renderer)."""
    paths = ReportPaths.for_study("paper", tmp_path_factory.mktemp("svg"))
    embedded = figures.figure(
        paths,
        module="bounds",
        step="worstcase-bounds",
        result=_bounds_result(),
        digest="d" * 12,
        alt="bracket",
        names=("bracket_figure",),
        tag="bracket",
    )
    assert isinstance(embedded, figures.Embedded), embedded
    (path,) = paths.figures.glob("*.svg")
    return path.read_bytes()


def _matplotlib_svg() -> bytes:
    """The same figure as matplotlib writes it under the report's settings, not compacted."""
    from workbench.figures.bounds import bracket_figure

    with matplotlib.rc_context(figures.SVG_RC):
        buf = io.BytesIO()
        bracket_figure(_bounds_result()).savefig(buf, format="svg", bbox_inches="tight")
    return buf.getvalue()


def test_report_svg_keeps_its_words_as_text_in_a_font_stack(bracket_svg) -> None:
    root = ET.fromstring(bracket_svg)
    texts = {"".join(e.itertext()): e for e in root.iter(f"{SVG}text")}
    for label in BRACKET_LABELS:
        assert label in texts, f"{label!r} not a <text>: {sorted(texts)}"
    for element in texts.values():
        family = re.search(r"font-family: ([^;]+)", element.get("style", ""))
        assert family, element.attrib
        stack = [f.strip(" '") for f in family.group(1).split(",")]
        assert stack[0] == "DejaVu Sans" and stack[-1] == "sans-serif", stack
    # no glyph outlines: matplotlib's "path" text defines DejaVuSans-XX glyphs and <use>s them;
    # the only shared paths left are markers (id m + 10 hex digits)
    assert b"DejaVuSans-" not in bracket_svg
    ids = [e.get("id", "") for e in root.iter(f"{SVG}path") if e.get("id")]
    assert ids and all(re.fullmatch(r"m[0-9a-f]{10}", i) for i in ids), ids
    assert len(bracket_svg) < 16_000  # 53 kB with glyph paths; about 12 kB as text


def _geometry(root: ET.Element) -> list[tuple[str, str, list[float], str]]:
    """Per element: tag, attribute, its numbers, and the attribute with its numbers blanked."""
    out = []
    for element in root.iter():
        for name, value in sorted(element.attrib.items()):
            if name in ("d", "x", "y", "width", "height", "viewBox", "transform"):
                numbers = [float(v) for v in re.findall(r"-?\d*\.?\d+", value)]
                shape = re.sub(r"[\s,]+", "", re.sub(r"-?\d*\.?\d+", "#", value))
                out.append((element.tag, name, numbers, shape))
    return out


def test_compact_svg_moves_no_coordinate_by_more_than_its_rounding() -> None:
    raw = _matplotlib_svg()
    small = figures.compact_svg(raw)
    assert len(small) < 0.8 * len(raw), (len(small), len(raw))
    a, b = ET.fromstring(raw), ET.fromstring(small)
    for metadata in a.findall(f"{SVG}metadata"):
        a.remove(metadata)  # the only element dropped
    ea, eb = list(a.iter()), list(b.iter())
    assert [e.tag for e in ea] == [e.tag for e in eb]
    assert [(e.text or "").strip() for e in ea] == [(e.text or "").strip() for e in eb]
    for x, y in zip(ea, eb, strict=True):
        for name in ("style", "id", "clip-path", "{http://www.w3.org/1999/xlink}href"):
            assert x.get(name) == y.get(name)
    ga, gb = _geometry(a), _geometry(b)
    assert len(ga) == len(gb) > 50
    worst = 0.0
    for (tag, name, na, sa), (_, _, nb, sb) in zip(ga, gb, strict=True):
        assert sa == sb and len(na) == len(nb), (tag, name)
        worst = max([worst, *(abs(u - v) for u, v in zip(na, nb, strict=True))])
    assert 0.001 < worst <= 0.5 * 10**-figures.SVG_DIGITS + 1e-9


def test_compact_svg_leaves_scale_factors_styles_and_words_alone() -> None:
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg">\n <g transform="translate(1.23456 -0.001) '
        b'scale(0.015625)" style="stroke-width: 0.123456">\n  <text x="3.14159">0.123456'
        b"</text>\n </g>\n</svg>"
    )
    assert figures.compact_svg(svg) == (
        b'<svg xmlns="http://www.w3.org/2000/svg"><g transform="translate(1.23 0) '
        b'scale(0.015625)" style="stroke-width: 0.123456"><text x="3.14">0.123456'
        b"</text></g></svg>"
    )


def test_pdf_draws_the_svg_words_as_text(bracket_svg) -> None:
    """WeasyPrint lays out the SVG's <text> with a real font: the words are in the PDF's text."""
    import base64

    from pypdf import PdfReader

    from workbench.report.pdf import html_to_pdf

    uri = "data:image/svg+xml;base64," + base64.b64encode(bracket_svg).decode()
    pdf = html_to_pdf(f'<html><body><img src="{uri}" style="width: 16cm"></body></html>')
    text = "".join(p.extract_text() or "" for p in PdfReader(io.BytesIO(pdf.payload)).pages)
    for label in BRACKET_LABELS:  # pypdf reads the SVG's words without their spaces
        assert "".join(label.split()) in "".join(text.split()), f"{label!r} not in {text!r}"
