"""Render ``index.html`` and ``report.pdf`` from saved results alone (``workbench report``).

The page is built from the Jinja2 templates in ``workbench/report/templates/`` and holds
everything inline (styles, figures as data URIs), so the single file can be mailed or archived.
Both files are written atomically and together, after both were rendered: an interrupted
rendering or a full disk leaves the previous report (page and PDF) as it was.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from jinja2 import (
    Environment,
    FileSystemLoader,
    StrictUndefined,
    TemplateError,
    select_autoescape,
)

from workbench.report import pdf as pdf_module
from workbench.report.context import SECTIONS, build_context
from workbench.report.saved import SavedRun, load_run
from workbench.results.outputs import atomic_write_files
from workbench.results.record import Result
from workbench.results.store import ReportPaths, ensure_writable
from workbench.study.model import Study

TEMPLATES = Path(__file__).resolve().parent / "templates"
TEMPLATE = "report.html.j2"
#: Sections built from step results; replaced by an error note if the template trips on one.
RESULT_SECTIONS = (
    "modal",
    "scenarios",
    "proofs",
    "worstcase",
    "redesign",
    "discrepancies",
    "export",
    "sweeps",
)


@lru_cache(maxsize=1)
def environment() -> Environment:
    """The Jinja2 environment of the report templates (autoescaped, strict about typos)."""
    return Environment(
        loader=FileSystemLoader(TEMPLATES),
        autoescape=select_autoescape(["html", "j2"], default_for_string=True),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def prepare(*, pdf: bool = True) -> None:
    """Load what rendering needs before any result is read: the templates, compiled, and with
    *pdf* WeasyPrint and its fonts (:func:`workbench.report.pdf.warm_up`). Rendering is the
    same with or without it; ``workbench run`` calls it while its last steps compute."""
    environment().get_template(TEMPLATE)
    if pdf:
        pdf_module.warm_up()


def render_html(
    paths: ReportPaths, *, current_hash: str | None = None, run: SavedRun | None = None
) -> str:
    """The report page for the run saved under *paths* (*run*: that run, already loaded)."""
    context = build_context(run if run is not None else load_run(paths), current_hash=current_hash)
    template = environment().get_template(TEMPLATE)
    try:
        return template.render(**context)
    except TemplateError as exc:  # a result of an unexpected shape: keep the rest readable
        reason = {"error": f"the template could not show this section ({exc})"}
        for name in RESULT_SECTIONS:
            context[name] = reason
        return template.render(**context)


def render_report(
    paths: ReportPaths,
    *,
    no_pdf: bool = False,
    current_hash: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> Result:
    """Render and write ``index.html`` (and ``report.pdf`` unless *no_pdf*).

    Parameters
    ----------
    paths
        Where the run was saved and where the report goes.
    no_pdf
        Skip the PDF.
    current_hash
        Hash of the study as loaded now, to flag results of an older version of it.
    progress
        Told in a few words what is being done (the HTML, then the PDF's stages and pages,
        :func:`~workbench.report.pdf.html_to_pdf`).

    Returns
    -------
    Result
        Kind ``report``: the paths written, the PDF's page count and the seconds taken.
    """
    t0 = time.perf_counter()
    ensure_writable(paths.root, create=False)
    run = load_run(paths)  # no saved run: refused before anything is created
    ensure_writable(paths.root)
    if progress is not None:
        progress("HTML")
    html = render_html(paths, current_hash=current_hash, run=run)
    document = (
        None if no_pdf else pdf_module.html_to_pdf(html, base_url=paths.root, progress=progress)
    )
    files = {paths.html: html.encode("utf-8")}
    if document is not None:
        files[paths.pdf] = document.payload
    atomic_write_files(files, mode=0o644)  # both or neither; a report is meant to be read
    data = {
        "html": str(paths.html),
        "pdf": None if document is None else str(paths.pdf),
        "pages": None if document is None else document.pages,
        "html_bytes": len(html.encode()),
        "sections": [name for name, _ in SECTIONS],
        "render_s": time.perf_counter() - t0,
    }
    return Result.create("report", data)


def render_study(
    study: Study, *, out: Path | None = None, no_pdf: bool = False, quiet: bool = False
) -> Result:
    """Re-render *study*'s report from the results of ``workbench run`` (``workbench report``).

    *out* is the reports folder (default ``reports``); the Result names the study. Progress
    goes to stderr unless *quiet* (:class:`~workbench.runtime.progress.Progress`).
    """
    from workbench.runtime.progress import Progress

    paths = ReportPaths.for_study(study.name, out)
    with Progress("report", total=1, quiet=quiet) as shown:

        def tell(words: str) -> None:
            shown.step(words, advance=0)

        result = render_report(paths, no_pdf=no_pdf, current_hash=study.hash, progress=tell)
        shown.step("written")
    return Result.create("report", result.data, study_name=study.name, study_hash=study.hash)
