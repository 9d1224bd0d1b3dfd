"""The PDF of the report: the same HTML, laid out by WeasyPrint for A4 paper.

The stylesheet's ``@page`` rules give page numbers ("Page n of N") and a running title, the
table of contents gets page numbers through ``target-counter``, and figures and table rows are
kept whole (``break-inside: avoid``). WeasyPrint makes PDF bookmarks from the headings.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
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


def html_to_pdf(html: str, *, base_url: str | Path | None = None) -> Pdf:
    """Lay out *html* as a PDF.

    Parameters
    ----------
    html
        The complete, self-contained report page.
    base_url
        Folder relative links resolve against (the report has none; kept for safety).

    Returns
    -------
    Pdf
        The PDF bytes and the number of pages.
    """
    from weasyprint import HTML

    with _quiet():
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
