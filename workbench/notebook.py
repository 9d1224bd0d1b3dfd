"""HTML tables for the ``_repr_html_`` of result records in notebooks."""

from __future__ import annotations

import html
import math
from collections.abc import Iterable
from typing import Any

__all__ = ["html_table", "short"]


def short(value: Any, digits: int = 6) -> str:
    """A value as short text: floats to *digits* significant digits, None as an em dash."""
    if value is None:
        return "\u2014"
    if isinstance(value, float) and math.isfinite(value):
        return f"{value:.{digits}g}"
    return str(value)


def html_table(rows: Iterable[tuple[str, Any]]) -> str:
    """A two-column HTML table of ``(name, value)`` rows, every cell escaped.

    Examples
    --------
    >>> from workbench.notebook import html_table
    >>> html_table([("verdict", "holds"), ("margin", 0.5)])
    '<table><tr><th>verdict</th><td>holds</td></tr><tr><th>margin</th><td>0.5</td></tr></table>'
    """
    cells = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(short(v))}</td></tr>" for k, v in rows
    )
    return f"<table>{cells}</table>"
