"""The PDF of the report: the same HTML, laid out by WeasyPrint for A4 paper.

The stylesheet's ``@page`` rules give page numbers ("Page n of N") and a running title, the
table of contents gets page numbers through ``target-counter``, and figures and table rows are
kept whole (``break-inside: avoid``). WeasyPrint makes PDF bookmarks from the headings.
"""

from __future__ import annotations

import contextlib
import logging
import re
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Pdf:
    """A rendered PDF: its bytes and its page count."""

    payload: bytes
    pages: int


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Keep WeasyPrint's CSS notes (screen-only properties it ignores) off the terminal."""
    loggers = [logging.getLogger(n) for n in ("weasyprint", "weasyprint.progress", "fontTools")]
    levels = [lg.level for lg in loggers]
    try:
        for lg in loggers:
            lg.setLevel(logging.ERROR)
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


#: WeasyPrint's progress messages (logger ``weasyprint.progress``) as the stages a reader is told
#: of: the styles, the boxes, the layout of each page (again where page numbers changed), the
#: PDF's writing. The parsing steps before them take milliseconds and are not reported.
_STAGES = (
    (re.compile(r"Step 3 - Applying CSS"), "PDF: applying the styles"),
    (re.compile(r"Step 4 - Creating formatting structure"), "PDF: building the boxes"),
    (re.compile(r"Step 5 - Creating layout - Page (\d+)$"), "PDF: laying out page {0}"),
    (
        re.compile(r"Step 5 - Creating layout - Repagination"),
        "PDF: laying out again (page numbers)",
    ),
    (re.compile(r"Step 6 - Creating PDF"), "PDF: writing"),
)
#: Least seconds between two reported pages of the layout (a stage change is always reported).
PAGE_EVERY_S = 0.5


class _Relay(logging.Handler):
    """Hands WeasyPrint's progress to *report* as :data:`_STAGES` words: each new stage, and
    the page being laid out at most every :data:`PAGE_EVERY_S` seconds."""

    def __init__(self, report: Callable[[str], None]) -> None:
        super().__init__(logging.INFO)
        self.report = report
        self.stage = ""
        self.last = -float("inf")

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        for pattern, words in _STAGES:
            match = pattern.match(message)
            if match is None:
                continue
            now = time.perf_counter()
            if pattern.pattern == self.stage and now - self.last < PAGE_EVERY_S:
                return
            self.stage, self.last = pattern.pattern, now
            self.report(words.format(*match.groups()))
            return


@contextlib.contextmanager
def _relayed(report: Callable[[str], None] | None) -> Iterator[None]:
    """While active, WeasyPrint's progress goes to *report* (:class:`_Relay`), and to nothing
    else: not to the terminal, not to the handlers of the root logger."""
    if report is None:
        yield
        return
    logger = logging.getLogger("weasyprint.progress")
    relay = _Relay(report)
    level, propagate = logger.level, logger.propagate
    logger.addHandler(relay)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(relay)
        logger.setLevel(level)
        logger.propagate = propagate


def html_to_pdf(
    html: str,
    *,
    base_url: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> Pdf:
    """Lay out *html* as a PDF.

    Parameters
    ----------
    html
        The complete, self-contained report page.
    base_url
        Folder relative links resolve against (the report has none; kept for safety).
    progress
        Called with a few words as the layout goes on (``"PDF: laying out page 12"``; see
        :data:`_STAGES`): a report's PDF takes seconds.

    Returns
    -------
    Pdf
        The PDF bytes and the number of pages.
    """
    from weasyprint import HTML

    with _quiet(), _relayed(progress):
        document = HTML(string=html, base_url=str(base_url) if base_url else None).render()
        payload = document.write_pdf()
    return Pdf(payload=bytes(payload or b""), pages=len(document.pages))


#: The page :func:`warm_up` lays out: one line in the report's font.
_WARM_UP = (
    '<html><head><style>body { font-family: "DejaVu Sans", sans-serif; }</style></head>'
    "<body><p>warm-up</p></body></html>"
)


def warm_up() -> None:
    """Import WeasyPrint and lay out a one-line page, so that the report's PDF starts with its
    modules loaded and its font map set up (about 1 s of a first run's serial end, measured).
    The report laid out after it is the same."""
    from weasyprint import HTML

    with _quiet():
        HTML(string=_WARM_UP).render()
