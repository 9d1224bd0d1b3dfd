"""``workbench report``: re-render the report from the saved results of ``workbench run``."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.commands.options import folder
from workbench.results.record import Result
from workbench.study.model import Study

HELP = "re-render the report from saved results alone"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=folder("--out"), default=None, help="reports folder")
    parser.add_argument("--no-pdf", action="store_true", help="skip the PDF")


def command(*, study: Study, out: Path | None = None, no_pdf: bool = False) -> Result:
    """:func:`workbench.report.render.render_study`."""
    from workbench.report.render import render_study

    return render_study(study, out=out, no_pdf=no_pdf)


def format_text(result: Result) -> str:
    """Where the report was written."""
    d = result.data
    lines = [f"report: {d['html']}"]
    if d.get("pdf"):
        lines.append(f"pdf:    {d['pdf']} ({d['pages']} pages)")
    lines.append(f"rendered in {d['render_s']:.1f} s")
    return "\n".join(lines)
