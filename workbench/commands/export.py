"""``workbench export``: the symbolic models as CasADi Functions, C code, MATLAB or JSON."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.commands.options import choice, folder
from workbench.export.write import FORMATS
from workbench.results.record import Result
from workbench.study.model import Study

HELP = "export the symbolic models"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", type=choice("--format", FORMATS), required=True, dest="fmt")
    parser.add_argument("--out", type=folder("--out"), required=True)


def command(*, study: Study, fmt: str, out: Path) -> Result:
    """:func:`workbench.export.write.write_export`."""
    from workbench.export.write import write_export

    return write_export(study=study, fmt=fmt, out=out)


def format_text(result: Result) -> str:
    """One line per file written."""
    data = result.data
    lines = [f"exported {data['format']} to {data['out']}:"]
    lines += [f"  {f}" for f in data["files"]]
    return "\n".join(lines)
