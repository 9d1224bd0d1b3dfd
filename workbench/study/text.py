"""The one reader and writer of a study file's lines: values, units, notes, CHOICE comments.

Study files document each number in a trailing comment (``length = 0.826  # m, L``) and mark
decisions the paper leaves open with ``# CHOICE: ...`` paragraphs above a table or a key. The
report shows both beside the values (:func:`parse_annotations`), so a reader sees where the
workbench had to choose.

The same line-level reading writes study files: :func:`set_values` rewrites values in place and
keeps every comment, :func:`dump_study` writes a complete file from a study's fields, and
:func:`with_header` replaces a file's opening comment (``workbench design`` uses all three, see
:mod:`workbench.design.studyfile`).
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

from workbench.study.model import DEFAULT_STUDY, Study

_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-]+)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^(\s*)([A-Za-z0-9_\-]+)(\s*=\s*)(.*)$")
_RULE = re.compile(r"^-{3,}\s*(.*?)\s*$")


def table_header(line: str) -> str | None:
    """The table a ``[table]`` header line opens (``[[array]]`` headers are not tables), else
    None."""
    match = _HEADER.match(line)
    return match.group(1) if match else None


def key_line(line: str) -> tuple[str, str, str, str] | None:
    """``(indent, key, separator, rest)`` of a ``key = value  # comment`` line, else None.

    *rest* is the value and its comment, as written (see :func:`value_and_comment`).
    """
    match = _KEY.match(line)
    return None if match is None else (match.group(1), match.group(2), match.group(3), match[4])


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
        header = table_header(line)
        if header is not None:
            table = header
            if caption:
                captions[table] = caption
                caption = ""
            flush(table, None)
            continue
        key = key_line(line)
        if key is not None:
            name = key[1]
            path = f"{table}.{name}" if table else name
            _, comment = value_and_comment(key[3])
            if comment:
                fields[path] = comment
            if block:
                flush(table, name)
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


def set_values(
    text: str,
    values: dict[str, Any],
    comment: Callable[[str, str | None], str],
    *,
    drop: Collection[str] = (),
) -> str:
    """*text* with each dotted key of *values* set in its table; every other line kept.

    A set key's line ends with ``  # comment(path, old)``, *old* being the value it replaces as
    written (None for a key added: at its table's end, or in a table appended to the file).
    Keys in *drop* are removed.
    """
    table = ""
    done: set[str] = set()
    out: list[str] = []
    ends: dict[str, int] = {}
    for line in text.splitlines():
        header = table_header(line)
        if header is not None:
            table = header
            out.append(line)
            ends[table] = len(out)
            continue
        key = key_line(line)
        if key is not None:
            indent, name, separator, rest = key
            path = f"{table}.{name}" if table else name
            if path in drop:
                continue
            if path in values:
                old, _ = value_and_comment(rest)
                line = (
                    f"{indent}{name}{separator}{toml_value(values[path])}  # {comment(path, old)}"
                )
                done.add(path)
        out.append(line)
        if line.strip() and not line.lstrip().startswith("#"):
            ends[table] = len(out)
    inserts: dict[int, list[str]] = {}
    appended: dict[str, list[str]] = {}
    for path in (p for p in values if p not in done):
        table_name, _, key_name = path.rpartition(".")
        entry = f"{key_name} = {toml_value(values[path])}  # {comment(path, None)}"
        if table_name in ends and table_name:
            inserts.setdefault(ends[table_name], []).append(entry)
        else:
            appended.setdefault(table_name, []).append(entry)
    for at in sorted(inserts, reverse=True):
        out[at:at] = inserts[at]
    for table_name, entries in appended.items():
        out += ["", f"[{table_name}]", *entries]
    return "\n".join(out) + "\n"


#: Tables written inline (``excitation = { ... }``) by :func:`dump_study`.
INLINE_TABLES = ("excitation", "noise", "reference", "ranges")


def dump_study(study: Study, comments: dict[str, str], *, drop: Collection[str] = ()) -> str:
    """A complete TOML file of *study* (tables in field order), without the keys in *drop*.

    A key of *comments* (a dotted path) gets the trailing comment ``  # comments[path]``.
    """
    raw = study.model_dump(mode="json", exclude_none=True)
    lines: list[str] = []

    def table(prefix: str, node: dict[str, Any]) -> None:
        scalars = {k: v for k, v in node.items() if not isinstance(v, dict) or k in INLINE_TABLES}
        if scalars and prefix:
            lines.extend(["", f"[{prefix}]"])
        for k, v in scalars.items():
            path = f"{prefix}.{k}" if prefix else k
            if path in drop:
                continue
            note = f"  # {comments[path]}" if path in comments else ""
            if isinstance(v, list) and v and isinstance(v[0], dict):
                continue
            lines.append(f"{k} = {toml_value(v)}{note}")
        for k, v in node.items():
            if isinstance(v, dict) and k not in INLINE_TABLES:
                table(f"{prefix}.{k}" if prefix else k, v)
            if isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    lines.extend(["", f"[[{k}]]"])
                    lines.extend(f"{ik} = {toml_value(iv)}" for ik, iv in item.items())

    table("", raw)
    return "\n".join(lines).lstrip("\n") + "\n"


def with_header(text: str, header: str) -> str:
    """*text* with its opening comment block (the lines before the first other line) replaced
    by *header* (comment lines, each ending in a newline), then one blank line."""
    lines = text.splitlines()
    start = 0
    while start < len(lines) and lines[start].lstrip().startswith("#"):
        start += 1
    rest = "\n".join(lines[start:]).lstrip("\n")
    return header + "\n" + rest + ("\n" if rest and not rest.endswith("\n") else "")
