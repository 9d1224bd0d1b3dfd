"""HTML tables for the ``_repr_html_`` of result records in notebooks."""

from __future__ import annotations

import html
import math
from collections.abc import Iterable
from typing import Any

__all__ = ["html_table", "result_rows", "short"]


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


def _get(data: Any, *keys: str) -> Any:
    for key in keys:
        data = data.get(key) if isinstance(data, dict) else None
    return data


def result_rows(kind: str, data: dict[str, Any]) -> list[tuple[str, Any]]:
    """The rows a notebook shows for a saved result of *kind* (its ``data``).

    A design result (``kind == "design"``) shows the chosen parameters beside the input
    design's, the certified bounds, the worst case found, the KYP margin, the control peak
    against its limit and the bound over the uncertainty box; any other result its scalar
    entries.

    Examples
    --------
    >>> from workbench.notebook import result_rows
    >>> result_rows("modes", {"elements": 6, "bare": {"hz": [1.2]}})
    [('result', 'modes'), ('elements', 6)]
    """
    rows: list[tuple[str, Any]] = [("result", kind)]
    if kind != "design":
        scalars = (str, int, float, bool, type(None))
        return rows + [(k, v) for k, v in data.items() if isinstance(v, scalars)]
    chosen, paper = data.get("chosen") or {}, data.get("paper") or {}
    rows += [
        ("objective", data.get("objective_used", data.get("objective"))),
        ("controller", data.get("controller")),
        ("dbar (V)", data.get("dbar")),
        ("horizon (s)", data.get("horizon_s")),
    ]
    for name, value in (chosen.get("parameters") or {}).items():
        before = _get(paper, "parameters", name)
        rows.append((f"{name} (input design)", f"{short(value, 4)} ({short(before, 4)})"))
    for key, label in (
        ("bound", "certified bound"),
        ("found", "worst case found"),
        ("kyp_margin", "strict KYP margin"),
        ("control_peak_v", "control peak (V)"),
    ):
        rows.append(
            (f"{label} (input design)", f"{short(chosen.get(key))} ({short(paper.get(key))})")
        )
    rows += [
        ("control peak limit (V)", _get(data, "limits", "control_peak_v")),
        ("certified over the uncertainty box", _get(data, "robust", "bound", "certified")),
        ("bound over the uncertainty box", _get(data, "robust", "bound", "bound")),
    ]
    return rows
