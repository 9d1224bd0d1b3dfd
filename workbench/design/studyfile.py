"""Write the redesigned study: the input study's text with the new values, each commented.

The input file is found as the report finds it (:func:`workbench.study.text.find_study_file`,
by content hash); every changed key is rewritten in place, keeping the file's own comments, with a
trailing ``# design: ...`` comment saying where the value came from and what it was. Keys that
point a study at its committed redesign (``design.redesign``, ``design.result``) are dropped, so
the redesign does not refer to itself. When the file cannot be found, a complete TOML is written
from the study's fields instead (:func:`dump_toml`), with the same comments on the changed keys.
The input's opening comment block is replaced by :func:`redesign_header`: the file is a redesign
of the input study by ``workbench design``, its objective, date and git commit.
"""

from __future__ import annotations

import json
import re
from typing import Any

from workbench.study.model import Study, study_from_dict
from workbench.study.text import find_study_file, value_and_comment

_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-]+)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^(\s*)([A-Za-z0-9_\-]+)(\s*=\s*)(.*)$")
DROPPED = ("design.redesign", "design.result")


def toml_value(value: Any) -> str:
    """A TOML literal of a number, string, bool, list or inline table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        inner = ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items() if v is not None)
        return "{ " + inner + " }"
    raise TypeError(f"no TOML literal for {type(value).__name__}")


def rewrite(text: str, changes: dict[str, Any], notes: dict[str, str]) -> str:
    """*text* with each dotted key of *changes* set (in its table), commented with *notes*.

    Keys of :data:`DROPPED` are removed. A changed key missing from its table is added at the
    table's end; a missing table is appended.
    """
    lines = text.splitlines()
    table = ""
    done: set[str] = set()
    out: list[str] = []
    ends: dict[str, int] = {}
    for line in lines:
        header = _HEADER.match(line)
        if header:
            table = header.group(1)
            out.append(line)
            ends[table] = len(out)
            continue
        key = _KEY.match(line)
        if key and not line.lstrip().startswith("#"):
            path = f"{table}.{key.group(2)}" if table else key.group(2)
            if path in DROPPED:
                continue
            if path in changes:
                old, _ = value_and_comment(key.group(4))
                note = notes.get(path, "workbench design")
                line = (
                    f"{key.group(1)}{key.group(2)}{key.group(3)}{toml_value(changes[path])}"
                    f"  # design: {note} (was {old})"
                )
                done.add(path)
        out.append(line)
        if line.strip() and not line.lstrip().startswith("#"):
            ends[table] = len(out)
    missing = [p for p in changes if p not in done]
    inserts: dict[int, list[str]] = {}
    appended: dict[str, list[str]] = {}
    for path in missing:
        table_name, _, key_name = path.rpartition(".")
        entry = f"{key_name} = {toml_value(changes[path])}  # design: {notes.get(path, '')}"
        if table_name in ends and table_name:
            inserts.setdefault(ends[table_name], []).append(entry)
        else:
            appended.setdefault(table_name, []).append(entry)
    for at in sorted(inserts, reverse=True):
        out[at:at] = inserts[at]
    for table_name, entries in appended.items():
        out += ["", f"[{table_name}]", *entries]
    return "\n".join(out) + "\n"


def dump_toml(study: Study, notes: dict[str, str]) -> str:
    """A complete TOML file of *study* (tables in field order), commented where *notes* say."""
    raw = study.model_dump(mode="json", exclude_none=True)
    lines: list[str] = []

    def table(prefix: str, node: dict[str, Any]) -> None:
        scalars = {k: v for k, v in node.items() if not isinstance(v, dict) or _inline(k, v)}
        if scalars and prefix:
            lines.extend(["", f"[{prefix}]"])
        for k, v in scalars.items():
            path = f"{prefix}.{k}" if prefix else k
            if path in DROPPED:
                continue
            note = f"  # design: {notes[path]}" if path in notes else ""
            if isinstance(v, list) and v and isinstance(v[0], dict):
                continue
            lines.append(f"{k} = {toml_value(v)}{note}")
        for k, v in node.items():
            if isinstance(v, dict) and not _inline(k, v):
                table(f"{prefix}.{k}" if prefix else k, v)
            if isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    lines.extend(["", f"[[{k}]]"])
                    lines.extend(f"{ik} = {toml_value(iv)}" for ik, iv in item.items())

    table("", raw)
    return "\n".join(lines).lstrip("\n") + "\n"


def _inline(key: str, value: dict[str, Any]) -> bool:
    return key in ("excitation", "noise", "reference", "ranges")


def redesign_header(study: Study, objective: str, ranked_by: str, meta: dict[str, Any]) -> str:
    """The opening comment of a redesign of *study*: what the file is and where it came from.

    Parameters
    ----------
    study
        The input study.
    objective, ranked_by
        The design's objective and what the Pareto points were ranked by.
    meta
        The design result's provenance (:func:`workbench.results.record.provenance`): ``created``
        and ``git_commit`` are quoted.
    """
    import textwrap

    commit = meta.get("git_commit") or "unknown"
    text = (
        f"The redesign of the study {study.name!r} (study hash {study.hash}), written by "
        f"`workbench design` on {meta.get('created', 'an unknown date')} (git commit {commit}). "
        f"Objective: {objective}, ranked by {ranked_by}. Every value the design changed carries "
        "a '# design:' comment with its old value; the design result (Pareto points, limits, "
        "robustness) is the .json file of the same name. The other comments are those of the "
        f"input study {study.name!r}."
    )
    lines = textwrap.wrap(text, width=97, break_long_words=False, break_on_hyphens=False)
    return "".join(f"# {line}\n" for line in lines)


def with_header(text: str, header: str) -> str:
    """*text* with its opening comment block (the lines before the first other line) replaced.

    The input study's own opening comment describes the input, not its redesign, so it goes.
    """
    lines = text.splitlines()
    start = 0
    while start < len(lines) and lines[start].lstrip().startswith("#"):
        start += 1
    rest = "\n".join(lines[start:]).lstrip("\n")
    return header + "\n" + rest + ("\n" if rest and not rest.endswith("\n") else "")


def redesign_text(
    study: Study, changes: dict[str, Any], notes: dict[str, str], header: str | None = None
) -> str:
    """The redesigned study file's text; re-validated (a ParameterError if it does not load).

    *header* (see :func:`redesign_header`) replaces the input file's opening comment.
    """
    import tomllib

    path, exact = find_study_file(study)
    if path is not None and exact:
        text = rewrite(path.read_text(encoding="utf-8"), changes, notes)
    else:
        from workbench.study.model import with_overrides

        changed = with_overrides(study, {k: v for k, v in changes.items() if k != "study.name"})
        raw = changed.model_dump(mode="python")
        raw["study"]["name"] = changes.get("study.name", raw["study"]["name"])
        raw["design"]["redesign"] = None
        raw["design"]["result"] = None
        text = dump_toml(study_from_dict(raw), notes)
    if header is not None:
        text = with_header(text, header)
    study_from_dict(tomllib.loads(text))
    return text
