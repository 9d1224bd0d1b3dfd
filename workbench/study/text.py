"""Read what a study file says beside its numbers: units, notes and the CHOICE comments.

Study files document each number in a trailing comment (``length = 0.826  # m, L``) and mark
decisions the paper leaves open with ``# CHOICE: ...`` paragraphs above a table or a key. The
report shows both beside the values, so a reader sees where the workbench had to choose.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

from workbench.study.model import DEFAULT_STUDY, Study

_HEADER = re.compile(r"^\[\s*([A-Za-z0-9_.\-]+)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^([A-Za-z0-9_\-]+)\s*=\s*(.*)$")
_RULE = re.compile(r"^-{3,}\s*(.*?)\s*$")


def _candidates() -> list[Path]:
    folders = [DEFAULT_STUDY.parent, Path.cwd() / "studies"]
    seen: list[Path] = []
    for folder in folders:
        for path in sorted(folder.glob("*.toml")) if folder.is_dir() else []:
            if path.resolve() not in seen:
                seen.append(path.resolve())
    return seen


def find_study_file(study: Study) -> tuple[Path | None, bool]:
    """The study file *study* was most likely loaded from.

    Looks in the package's ``studies/`` and in ``./studies``: first for a file whose content
    hash equals the study's, then for one with the same ``[study] name``.

    Returns
    -------
    (path or None, exact)
        *exact* is True when the file's content hash matches (same numbers).
    """
    from workbench.study.model import load_study

    by_name = None
    for path in _candidates():
        try:
            candidate = load_study(path)
        except Exception:  # another file's problem is not this study's
            continue
        if candidate.hash == study.hash:
            return path, True
        if by_name is None and candidate.name == study.name:
            by_name = path
    return by_name, False


def value_and_comment(text: str) -> tuple[str, str]:
    """Split ``value  # comment`` at the first ``#`` outside a string."""
    quote = ""
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return text[:i].strip(), text[i + 1 :].strip()
    return text.strip(), ""


def _split_block(lines: list[str]) -> tuple[list[str], list[str]]:
    """A comment block -> (notes, choices); each ``CHOICE:`` starts a new choice."""
    text = " ".join(line.strip() for line in lines if line.strip())
    if not text:
        return [], []
    parts = re.split(r"\bCHOICE:\s*", text)
    notes = [parts[0].strip()] if parts[0].strip() else []
    return notes, [p.strip() for p in parts[1:] if p.strip()]


def parse_annotations(text: str) -> dict[str, Any]:
    """Units, notes and choices of a study file's text.

    Returns
    -------
    dict
        ``fields``: dotted path -> trailing comment; ``sections``: table -> caption;
        ``notes`` and ``choices``: lists of ``{"section", "field", "text"}`` (field None when
        the comment stands above a table header); ``preamble``: the file's opening comment.
    """
    fields: dict[str, str] = {}
    captions: dict[str, str] = {}
    notes: list[dict[str, Any]] = []
    choices: list[dict[str, Any]] = []
    preamble: list[str] = []
    block: list[str] = []
    caption = ""
    table = ""
    started = False

    def flush(section: str, key: str | None) -> None:
        some_notes, some_choices = _split_block(block)
        for note in some_notes:
            notes.append({"section": section, "field": key, "text": note})
        for choice in some_choices:
            choices.append({"section": section, "field": key, "text": choice})
        block.clear()

    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("#"):
            body = line.lstrip("#").strip()
            rule = _RULE.match(body)
            if rule:
                caption = rule.group(1)
                flush(table, None)
            else:
                block.append(body)
            continue
        if not line:
            if not started and block:
                preamble.extend(block)
                block.clear()
            continue
        started = True
        header = _HEADER.match(line)
        if header:
            table = header.group(1)
            if caption:
                captions[table] = caption
                caption = ""
            flush(table, None)
            continue
        key = _KEY.match(line)
        if key:
            path = f"{table}.{key.group(1)}" if table else key.group(1)
            _, comment = value_and_comment(key.group(2))
            if comment:
                fields[path] = comment
            if block:
                flush(table, key.group(1))
    return {
        "fields": fields,
        "sections": captions,
        "notes": notes,
        "choices": choices,
        "preamble": " ".join(preamble),
    }


def describe_study(study: Study) -> dict[str, Any]:
    """Annotations of *study*'s file, with where they came from (for the manifest)."""
    none: dict[str, Any] = {"path": None, "exact": False, "fields": {}, "sections": {}}
    none.update({"notes": [], "choices": [], "preamble": ""})
    path, exact = find_study_file(study)
    if path is None:
        return none
    try:
        text = path.read_text(encoding="utf-8")
        tomllib.loads(text)
        annotations = parse_annotations(text)
    except (OSError, tomllib.TOMLDecodeError):
        return none
    return {"path": str(path), "exact": exact, **annotations}


def _float(value: float) -> str:
    """The shortest literal that reads back as *value*; large and small ones as 7.03e10."""
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        return repr(value)
    for digits in range(17):
        text = f"{value:.{digits}e}"
        if float(text) == value:
            mantissa, exponent = text.split("e")
            if "." not in mantissa:
                mantissa += ".0"
            return f"{mantissa}e{int(exponent)}"
    return repr(value)  # pragma: no cover - 17 digits always round-trip


def toml_value(value: Any) -> str:
    """A TOML literal of a number, string, bool, list or inline table.

    Examples
    --------
    >>> from workbench.study.text import toml_value
    >>> toml_value([1.0, 2]), toml_value({"kind": "sine", "amplitude": 1.0}), toml_value(True)
    ('[1.0, 2]', '{ kind = "sine", amplitude = 1.0 }', 'true')
    >>> toml_value(7.03e10), toml_value(1.8e-10), toml_value(0.00253)
    ('7.03e10', '1.8e-10', '0.00253')
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        inner = ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items() if v is not None)
        return "{ " + inner + " }"
    raise TypeError(f"no TOML literal for {type(value).__name__}")
