"""Small, total formatting helpers for the report: any value in, a short string out."""

from __future__ import annotations

import json
import math
from typing import Any

#: Verdict words of the steps, mapped to the report's three outcomes for a claim of the paper.
OUTCOME = {
    "holds": "reproduced",
    "reproduced": "reproduced",
    "true": "reproduced",
    "yes": "reproduced",
    "fails": "contradicted",
    "contradicted": "contradicted",
    "false": "contradicted",
    "no": "contradicted",
    "inconclusive": "inconclusive",
}


def num(value: Any, digits: int = 5) -> str:
    """A number with *digits* significant digits; other values as text; None as an em dash."""
    if value is None:
        return "\u2014"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "\u221e" if value > 0 else "-\u221e"
        if value != 0 and (abs(value) >= 10**digits or abs(value) < 1e-3):
            return f"{value:.{max(digits - 1, 1)}e}"
        return f"{value:.{digits}g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(num(v, digits) for v in value) + "]"
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True, default=str)
    return str(value)


def pct(value: Any) -> str:
    """A relative error as a signed percentage (0.0123 -> ``+1.23 %``)."""
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        return num(value)
    return f"{100 * value:+.3g} %"


def rel_error(computed: Any, reference: Any) -> float | None:
    """(computed - reference) / reference, or None when either is not a finite number."""
    try:
        c, r = float(computed), float(reference)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(c) and math.isfinite(r)) or r == 0:
        return None
    return (c - r) / r


def outcome(verdict: Any) -> str:
    """``reproduced``, ``contradicted``, ``inconclusive`` or ``not available`` for a verdict."""
    if isinstance(verdict, bool):
        return "reproduced" if verdict else "contradicted"
    return OUTCOME.get(str(verdict).strip().lower(), "inconclusive" if verdict else "not available")


def text(value: Any) -> str:
    """Evidence of any shape as readable text (dicts as ``key: value`` parts)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        return "; ".join(
            f"{k}: {text(v) if isinstance(v, dict | list) else num(v)}" for k, v in value.items()
        )
    if isinstance(value, list):
        return "; ".join(text(v) if isinstance(v, dict | list) else num(v) for v in value)
    return num(value)


def get(data: Any, path: str, default: Any = None) -> Any:
    """``data["a"]["b"]`` for ``path="a.b"``, or *default* where any level is missing."""
    node = data
    for key in path.split("."):
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and key.isdigit() and int(key) < len(node):
            node = node[int(key)]
        else:
            return default
    return node


def _item(value: Any, depth: int, *, flat: bool = False) -> str:
    if isinstance(value, str):
        return value if len(value) <= 400 else value[:400].rsplit(" ", 1)[0] + " \u2026"
    if value is None or isinstance(value, bool | int | float):
        return num(value)
    if isinstance(value, list | tuple):
        if all(not isinstance(v, list | tuple | dict) for v in value):
            return num(list(value)) if len(value) <= 6 else f"{len(value)} values"
        if all(isinstance(v, list | tuple) for v in value):
            return f"{len(value)}\u00d7{len(value[0]) if value else 0} matrix"
        if depth == 0 and len(value) <= 8 and all(isinstance(v, dict) for v in value):
            return "[" + "; ".join(_item(v, 1, flat=True) for v in value) + "]"
        return f"{len(value)} items"
    if isinstance(value, dict):
        if flat:  # one record of a list: its scalar fields
            return ", ".join(
                f"{k}: {_item(v, depth + 1)}" for k, v in value.items() if not isinstance(v, dict)
            )
        if depth > 0:
            return f"{len(value)} entries"
        return "{" + ", ".join(f"{k}: {_item(v, depth + 1)}" for k, v in value.items()) + "}"
    return str(value)


def brief(value: Any, limit: int = 700) -> str:
    """Evidence shortened for reading: explanations first, then numbers; matrices summarised.

    The full evidence stays in the saved result; this is what fits in a table cell.
    """
    if not isinstance(value, dict):
        out = _item(value, 0)
    else:
        ordered = sorted(value.items(), key=lambda kv: (not isinstance(kv[1], str), 0))
        out = "; ".join(f"{k}: {_item(v, 0)}" for k, v in ordered)
    if len(out) <= limit:
        return out
    return out[:limit].rsplit(" ", 1)[0] + " \u2026"


def equation(value: Any) -> str:
    """``"14-21"`` -> ``"eqs 14-21"``, ``"27"`` -> ``"eq 27"``; other text unchanged."""
    label = text(value).strip()
    if not label or not label[0].isdigit():
        return label
    head = label.split(" ", 1)[0]
    plural = any(ch in head for ch in "-,")
    return ("eqs " if plural else "eq ") + label


def study_path(path: Any) -> str:
    """A study file's path as a shared report shows it: never the machine's absolute path.

    Relative to the working folder when the file is inside it; ``workbench/studies/NAME`` for a
    study shipped with the package; else the file name alone (the study's content hash, shown
    beside it, identifies it).

    Examples
    --------
    >>> from workbench.report.fmt import study_path
    >>> import workbench.study.model as m
    >>> study_path(m.DEFAULT_STUDY), study_path("/home/someone/tmp/x/mybeam.toml")
    ('workbench/studies/paper.toml', 'mybeam.toml')
    >>> study_path(None)
    'not found'
    """
    from pathlib import Path

    from workbench.study.model import DEFAULT_STUDY

    if not path:
        return "not found"
    file = Path(str(path))
    shipped = DEFAULT_STUDY.parent.resolve()
    try:  # first: an installed package may itself lie inside the working folder
        return "workbench/studies/" + file.resolve().relative_to(shipped).as_posix()
    except (OSError, ValueError):
        pass
    try:
        return file.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except (OSError, ValueError):
        return file.name
