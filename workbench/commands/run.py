"""``workbench run``: every step of a study, cached, then the HTML and PDF report."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.commands.options import folder
from workbench.results.record import Result
from workbench.study.model import Study

HELP = "run every step and write reports/<study>/index.html and report.pdf"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true", help="recompute even cached steps")
    parser.add_argument("--out", type=folder("--out"), default=None, help="reports folder")
    parser.add_argument("--no-pdf", action="store_true", help="skip the PDF")


def command(
    *, study: Study, force: bool = False, out: Path | None = None, no_pdf: bool = False
) -> Result:
    """:func:`workbench.pipeline.run.run`."""
    from workbench.pipeline.run import run

    return run(study, out=out, force=force, no_pdf=no_pdf)


def format_text(result: Result) -> str:
    """A table of the steps (status, seconds) and where the report was written."""
    lines = [f"{'step':22s} {'status':12s} {'seconds':>8s}  note"]
    for s in result.data["steps"]:
        secs = s.get("wall_s")
        shown = f"{secs:8.2f}" if isinstance(secs, int | float) else f"{'':8s}"
        lines.append(f"{s['name']:22s} {s['status']:12s} {shown}  {s.get('message', '')}"[:160])
    lines.append(
        f"report: {result.data['html']}" + (f", {result.data['pdf']}" * bool(result.data["pdf"]))
    )
    if result.data.get("report_s") == 0.0:
        lines.append("report unchanged (no step, study or report code changed)")
    lines.append(f"total: {result.data['wall_s']:.1f} s")
    return "\n".join(lines)
