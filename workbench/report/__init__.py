"""HTML and PDF reports rendered from saved results only.

:mod:`~workbench.report.saved` (a run's saved steps, loaded and checked),
:mod:`~workbench.report.context` (the template context, section by section:
:mod:`~workbench.report.modal`, :mod:`~workbench.report.parameters`,
:mod:`~workbench.report.scenarios`, :mod:`~workbench.report.verification`,
:mod:`~workbench.report.redesign`, :mod:`~workbench.report.extras`, formatted by
:mod:`~workbench.report.fmt`), :mod:`~workbench.report.figures` (figures rendered and embedded),
:mod:`~workbench.report.render` (the HTML), :mod:`~workbench.report.pdf` (the PDF from the same
HTML) and :mod:`~workbench.report.browser` (checking the page in a headless browser).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "SavedRun",
    "SavedStep",
    "load_run",
    "build_context",
    "render_html",
    "render_report",
    "Pdf",
    "html_to_pdf",
    "PageCheck",
    "find_chromium",
    "inspect_page",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.report.browser import PageCheck, find_chromium, inspect_page
    from workbench.report.context import build_context
    from workbench.report.pdf import Pdf, html_to_pdf
    from workbench.report.render import render_html, render_report
    from workbench.report.saved import SavedRun, SavedStep, load_run

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "SavedRun": "workbench.report.saved",
        "SavedStep": "workbench.report.saved",
        "load_run": "workbench.report.saved",
        "build_context": "workbench.report.context",
        "render_html": "workbench.report.render",
        "render_report": "workbench.report.render",
        "Pdf": "workbench.report.pdf",
        "html_to_pdf": "workbench.report.pdf",
        "PageCheck": "workbench.report.browser",
        "find_chromium": "workbench.report.browser",
        "inspect_page": "workbench.report.browser",
    },
)
