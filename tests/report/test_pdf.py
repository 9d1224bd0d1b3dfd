"""The PDF report: opens, numbered pages, a table of contents that points right, whole figures."""

from __future__ import annotations

import re

import pytest
from pypdf import PdfReader

from workbench.report.context import SECTIONS


@pytest.fixture(scope="module")
def reader(rendered) -> PdfReader:
    return PdfReader(str(rendered.paths.pdf))


@pytest.fixture(scope="module")
def texts(reader) -> list[str]:
    return [page.extract_text() or "" for page in reader.pages]


def test_pdf_opens_with_numbered_pages(rendered, reader, texts) -> None:
    n = len(reader.pages)
    assert n == rendered.result.data["pages"]
    assert n >= len(SECTIONS)  # each major section starts a page
    for i, text in enumerate(texts, start=1):
        assert f"Page {i} of {n}" in text, f"page {i} lacks its number"


def test_pdf_text_holds_table3_and_every_claim(texts, claim_ids) -> None:
    text = " ".join(texts)
    for value in ("9.5663", "60.085", "170.17", "10.266", "63.415", "176.96", "7.6051", "9.6101"):
        assert value in text, value
    for cid in claim_ids:
        assert cid in text, cid


def test_table_of_contents_matches_bookmarks(reader, texts) -> None:
    outline: dict[str, int] = {}

    def walk(items: list) -> None:
        for item in items:
            if isinstance(item, list):
                walk(item)
            else:
                outline.setdefault(item.title, reader.get_destination_page_number(item) + 1)

    walk(reader.outline)
    contents = " ".join(texts[:2])
    for _, title in SECTIONS:
        assert title in outline, f"no bookmark for {title}"
        match = re.search(re.escape(title) + r"\s*\.*\s*(\d+)", contents)
        assert match, f"{title} not in the table of contents"
        assert int(match.group(1)) == outline[title], title


@pytest.fixture(scope="module")
def layout(rendered):
    """WeasyPrint's laid-out pages of the same HTML (to look at the boxes)."""
    from weasyprint import HTML

    return HTML(string=rendered.paths.html.read_text()).render()


def test_figures_are_not_split_across_pages(layout) -> None:
    pages_of: dict[int, set[int]] = {}
    for number, page in enumerate(layout.pages):
        for box in page._page_box.descendants():
            if getattr(box, "element_tag", None) == "figure":
                pages_of.setdefault(id(box.element), set()).add(number)
    assert pages_of, "the report has figures"
    assert all(len(pages) == 1 for pages in pages_of.values())


def test_nothing_is_wider_than_the_page(layout) -> None:
    for number, page in enumerate(layout.pages, start=1):
        box = page._page_box
        right = box.content_box_x() + box.width
        for child in box.descendants():
            if getattr(child, "element_tag", None) in ("table", "figure", "img", "p", "dl"):
                overflow = child.position_x + child.margin_width() - right
                assert overflow <= 1, f"a {child.element_tag} on page {number} overflows"


def _pieces(text: str) -> list[str]:
    return [p for p in re.split(r"\s+|(?<=-)", text) if p]


def test_no_table_header_breaks_inside_a_word(layout) -> None:
    """Headers wrap at spaces only: no "controlle / r" or "verdic / t" in a narrow column."""
    from weasyprint.formatting_structure.boxes import LineBox, TextBox

    broken: list[str] = []
    for page in layout.pages:
        for box in page._page_box.descendants():
            if getattr(box, "element_tag", None) != "th" or isinstance(box, LineBox | TextBox):
                continue
            lines = [
                "".join(t.text for t in line.descendants() if isinstance(t, TextBox))
                for line in box.descendants()
                if isinstance(line, LineBox)
            ]
            whole = "".join(box.element.itertext())
            words = set(_pieces(whole))  # a line may end at a space or after a hyphen
            if any(token not in words for line in lines for token in _pieces(line)):
                broken.append(f"{whole!r} -> {lines!r}")
    assert not broken, broken[:5]


def test_the_pdf_tells_its_stages_and_pages_and_is_the_same_pdf(capsys) -> None:
    """``html_to_pdf(progress=...)`` hands on WeasyPrint's stages in order, the pages it lays
    out (at most every ``PAGE_EVERY_S``), prints nothing itself, leaves WeasyPrint's progress
    logger as it found it, and lays out the same PDF as without it."""
    import logging

    from workbench.report import pdf

    page = (
        "<html><body>"
        + "".join(
            f'<h2 style="break-before: page">Part {i}</h2><p>tip {i} mm</p>' for i in range(6)
        )
        + "</body></html>"
    )
    logger = logging.getLogger("weasyprint.progress")
    state = (logger.level, logger.propagate, list(logger.handlers))
    plain = pdf.html_to_pdf(page)
    told: list[str] = []
    with_progress = pdf.html_to_pdf(page, progress=told.append)
    assert (logger.level, logger.propagate, list(logger.handlers)) == state
    assert capsys.readouterr().err == ""
    assert with_progress.pages == plain.pages == 6
    assert with_progress.payload == plain.payload
    stages = ["PDF: applying the styles", "PDF: building the boxes", "PDF: writing"]
    assert [t for t in told if t in stages] == stages
    pages = [t for t in told if t.startswith("PDF: laying out page ")]
    assert pages and pages[0] == "PDF: laying out page 1"  # a new stage is always told
    assert told.index(pages[0]) < told.index("PDF: writing")
    assert all(1 <= int(t.rsplit(" ", 1)[1]) <= 6 for t in pages)


def test_relayed_pages_are_told_at_most_every_half_second(monkeypatch) -> None:
    """Pages of one stage closer than ``PAGE_EVERY_S`` are dropped; a new stage never is."""
    import logging

    from workbench.report import pdf

    clock = iter([0.0, 0.1, 0.2, 0.7, 0.8, 0.9])
    monkeypatch.setattr(pdf.time, "perf_counter", lambda: next(clock))
    told: list[str] = []
    relay = pdf._Relay(told.append)
    messages = [f"Step 5 - Creating layout - Page {i}" for i in (1, 2, 3, 4, 5)]
    for message in [*messages, "Step 6 - Creating PDF"]:
        relay.emit(logging.LogRecord("weasyprint.progress", logging.INFO, "", 0, message, (), None))
    assert told == ["PDF: laying out page 1", "PDF: laying out page 4", "PDF: writing"]
