"""``workbench new FILE.toml [--from STUDY]``: write a complete, commented study to start from.

The study is generated from the schema by :func:`workbench.study.template.write_study_template`
(the paper's values as placeholders, or ``--from``'s); this module only wraps it for the CLI.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.results.record import Result
from workbench.study.model import load_study
from workbench.study.template import write_study_template

HELP = "write a complete, commented study to start from"
STUDY = False  # takes FILE, not a study


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, metavar="FILE", help="the study file to write (.toml)")
    parser.add_argument("--from", dest="source", default=None, help="study whose values to copy")


def command(*, file: Path, source: str | None = None) -> Result:
    """Write the study to *file* (new, ``.toml``) from *source* (default: the paper's values)."""
    written = write_study_template(file, source)
    study = load_study(written)
    data = {"file": str(written), "source": source}
    return Result.create("new", data, study_name=study.name, study_hash=study.hash)


def format_text(result: Result) -> str:
    """Where the study was written, and what to run next."""
    file = result.data["file"]
    return f"study written: {file}\nnext: workbench modes {file}"
