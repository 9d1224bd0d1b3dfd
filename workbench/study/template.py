"""A complete, commented study file generated from the schema (``workbench new``).

:func:`study_template` writes every section and field of :class:`~workbench.study.model.Study`,
each with its meaning, unit, allowed range and default taken from the schema
(:func:`workbench.study.reference.field_docs`), the values of a source study as placeholders (the
paper's by default) and the source file's ``CHOICE`` comments above the keys and tables they
explain (:func:`workbench.study.text.parse_annotations`). Optional sections the source leaves
out are written commented out, with every key they take.

:func:`write_study_template` writes it to a new file, refusing to replace a file unless it is a
template written here and left unedited (the rule of every ``--out``:
:func:`workbench.results.outputs.check_output_file`).
"""

from __future__ import annotations

import hashlib
import re
import textwrap
import typing
from pathlib import Path
from typing import Any

from workbench.errors import ParameterError
from workbench.results.outputs import atomic_write_text, check_output_file
from workbench.study.fields import MAX_NAME, NAME_PATTERN, StudyModel
from workbench.study.model import DEFAULT_STUDY, Study, load_study, study_from_dict
from workbench.study.reference import NAME, REQUIRED, FieldDoc, field_docs, section_of
from workbench.study.text import parse_annotations, toml_value

__all__ = ["DROPPED", "study_template", "write_study_template", "written_here"]

#: Keys that point a study at its own committed redesign: a new study does not inherit them.
DROPPED = ("design.redesign", "design.result")

WIDTH = 100
_MARK = "# Written by `workbench new`"
_RULE = "# " + "-" * 64


def _wrap(text: str, indent: str = "") -> list[str]:
    return textwrap.wrap(
        " ".join(text.split()), WIDTH, initial_indent=f"{indent}# ", subsequent_indent=f"{indent}# "
    )


def _describe(doc: FieldDoc) -> str:
    """``meaning [unit; range; default]`` of a leaf field, for its comment."""
    facts = [f"unit {doc.unit}"]
    if doc.range:
        facts.append(doc.range)
    if doc.default is REQUIRED:
        facts.append("required")
    elif doc.default is None:
        facts.append("optional")
    else:
        facts.append(f"default {toml_value(doc.default)}")
    return f"{doc.description} [{'; '.join(facts)}]"


def _section_model(model: type[StudyModel], key: str) -> tuple[type[StudyModel] | None, str]:
    """The section model field *key* of *model* holds and its kind ("", "dict", "list")."""
    inner, tail = section_of(model.model_fields[key].annotation)
    kind = {"": "", "." + NAME: "dict", "[]": "list"}[tail]
    return inner, kind


def _is_table_leaf(model: type[StudyModel], key: str) -> bool:
    """A leaf field that holds a table of values (``design.ranges``): written as a table."""
    annotation = model.model_fields[key].annotation
    return typing.get_origin(annotation) is dict and _section_model(model, key)[0] is None


class _Writer:
    def __init__(self, docs: dict[str, FieldDoc], annotations: dict[str, Any]) -> None:
        self.docs = docs
        self.choices: list[dict[str, Any]] = annotations.get("choices", [])
        self.comments: dict[str, str] = annotations.get("fields", {})
        self.lines: list[str] = []

    def choice_lines(self, section: str, field: str | None, indent: str = "") -> list[str]:
        out: list[str] = []
        for choice in self.choices:
            if choice["section"] == section and choice["field"] == field:
                out += _wrap("CHOICE: " + choice["text"], indent)
        return out

    def table(
        self,
        model: type[StudyModel],
        values: dict[str, Any] | None,
        path: str,
        schema: str,
        *,
        header: str | None = None,
        commented: bool = False,
    ) -> None:
        """Write the table at *path* (its schema path *schema*) and its sub-tables."""
        c = "# " if commented else ""
        doc = self.docs.get(schema.removesuffix("." + NAME).removesuffix("[]"))
        if all(_section_model(model, key)[0] is not None for key in model.model_fields):
            for key in model.model_fields:  # no keys of its own: only its sub-tables
                inner, _ = _section_model(model, key)
                value = None if values is None else values.get(key)
                assert inner is not None
                self.table(inner, value, f"{path}.{key}", f"{schema}.{key}", commented=commented)
            return
        self.lines += ["", _RULE + f" [{path}]"]
        caption = " ".join((model.__doc__ or "").strip().split("\n\n")[0].split())
        self.lines += _wrap(caption)
        if doc is not None and doc.description and doc.description != caption:
            self.lines += _wrap(doc.description)
        if commented:
            self.lines += _wrap(
                "Optional, left out here: remove the leading '# ' of the lines below to give it."
            )
        self.lines += self.choice_lines(path, None)
        self.lines.append(c + (header or f"[{path}]"))
        later: list[tuple[str, Any]] = []
        for key in model.model_fields:
            inner, kind = _section_model(model, key)
            value = None if values is None else values.get(key)
            if inner is not None or _is_table_leaf(model, key):
                later.append((key, value))
                continue
            leaf = self.docs[f"{schema}.{key}"]
            self.lines += _wrap(_describe(leaf))
            self.lines += self.choice_lines(path, key)
            if value is None:
                example = "" if leaf.default in (REQUIRED, None) else toml_value(leaf.default)
                self.lines.append(f"# {key} = {example}".rstrip())
            else:
                self.lines.append(f"{c}{key} = {toml_value(value)}")
        for key, value in later:
            inner, kind = _section_model(model, key)
            sub_schema = f"{schema}.{key}"
            if inner is None:  # a table of plain values, e.g. design.ranges
                self.leaf_table(f"{path}.{key}", sub_schema, value or {}, commented)
            elif kind == "dict":
                for name, entry in (value or {}).items():
                    self.table(inner, entry, f"{path}.{key}.{_key(name)}", f"{sub_schema}.{NAME}")
            elif kind == "list":
                for entry in value or []:
                    self.table(
                        inner, entry, f"{path}.{key}", f"{sub_schema}[]", header=f"[[{path}.{key}]]"
                    )
            else:
                self.table(
                    inner, value, f"{path}.{key}", sub_schema, commented=commented or value is None
                )

    def leaf_table(self, path: str, schema: str, value: dict[str, Any], commented: bool) -> None:
        doc = self.docs[schema]
        self.lines += ["", _RULE + f" [{path}]"]
        self.lines += _wrap(_describe(doc))
        self.lines += self.choice_lines(path, None)
        c = "# " if commented else ""
        self.lines.append(f"{c}[{path}]")
        for key, entry in value.items():
            self.lines += self.choice_lines(path, key)
            note = self.comments.get(f"{path}.{key}")
            self.lines.append(f"{c}{key} = {toml_value(entry)}" + (f"  # {note}" if note else ""))


def _key(name: str) -> str:
    """*name* as a TOML key: bare when it can be, else quoted (a scenario called ``a.b``)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else toml_value(name)


def _name_for(file: Path) -> str:
    stem = file.stem
    ok = re.fullmatch(NAME_PATTERN, stem) and len(stem) <= MAX_NAME
    return stem if ok else "my-beam"


def study_template(
    source: Study | None = None, *, name: str = "my-beam", source_text: str | None = None
) -> str:
    """The text of a complete, commented study.

    Parameters
    ----------
    source : Study, optional
        The study whose values fill the template (default: the paper's,
        :data:`~workbench.study.model.DEFAULT_STUDY`). Its ``[study] name`` becomes *name*, and
        the keys of :data:`DROPPED` are left out.
    name : str
        The new study's name (also its reports folder's name).
    source_text : str, optional
        The source's file text, whose ``CHOICE`` comments are copied (default: the paper's
        file when *source* is None, none otherwise).

    Returns
    -------
    str
        TOML that :func:`~workbench.study.model.load_study` loads into the source's values.

    Examples
    --------
    >>> import tomllib
    >>> from workbench.study.template import study_template
    >>> text = study_template(name="steel")
    >>> tomllib.loads(text)["beam"]["length"], "# CHOICE:" in text
    (0.826, True)
    """
    placeholders = source is None
    if source is None:
        source = load_study(DEFAULT_STUDY)
        if source_text is None:
            source_text = DEFAULT_STUDY.read_text(encoding="utf-8")
    values = source.model_dump(mode="json")
    values["study"]["name"] = name
    if placeholders:
        values["study"]["title"] = "My beam (the paper's values as placeholders)"
        values["study"]["description"] = (
            "Replace each value with your beam's; every key says its unit and allowed range."
        )
    for path in DROPPED:
        section, key = path.split(".")
        values[section][key] = None
    study_from_dict(values)  # what is written must load
    annotations = parse_annotations(source_text) if source_text else {}
    writer = _Writer({d.path: d for d in field_docs()}, annotations)
    for key in Study.model_fields:
        inner, kind = _section_model(Study, key)
        assert inner is not None  # every top-level field of a study is a section
        if kind == "dict":
            for entry_name, entry in values[key].items():
                writer.table(inner, entry, f"{key}.{_key(entry_name)}", f"{key}.{NAME}")
        elif kind == "list":
            for entry in values[key]:
                writer.table(inner, entry, key, f"{key}[]", header=f"[[{key}]]")
        else:
            writer.table(inner, values[key], key, key)
    body = "\n".join(writer.lines).lstrip("\n") + "\n"
    intro = [
        f"{_MARK} (content {_digest(body)}; edit freely: an edited file is never replaced).",
        "# A complete study: every section and key, each with its meaning, unit, range and",
        f"# default from the schema, and the values of {source.name!r} as placeholders. Check it",
        "# with `workbench modes FILE`; the full reference is the documentation's study page.",
        "# Unit '-': a dimensionless number, or a key that is not a quantity (a name, a choice).",
    ]
    if DROPPED:
        intro += _wrap(
            "design.redesign and design.result are left out: they name a committed redesign of "
            "the source study, which is not a redesign of this one."
        )
    return "\n".join(intro) + "\n\n" + body


def _digest(body: str) -> str:
    return hashlib.sha256(body.encode()).hexdigest()[:16]


def written_here(path: Path) -> bool:
    """Whether *path* is a template :func:`study_template` wrote and nobody edited since."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    first, _, rest = text.partition("\n")
    match = re.match(re.escape(_MARK) + r" \(content ([0-9a-f]{16});", first)
    if match is None:
        return False
    body = rest.partition("\n\n")[2]
    return _digest(body) == match.group(1)


def write_study_template(
    file: str | Path, source: str | Path | None = None, *, option: str = "FILE"
) -> Path:
    """Write a complete, commented study to *file* (a new ``.toml`` file) and return its path.

    Parameters
    ----------
    file : str or Path
        The study file to write; it must end in ``.toml`` and be new (or an unedited template).
    source : str or Path, optional
        A study file whose values (and CHOICE comments) to copy; default: the paper's.
    option : str
        The name of *file* in error messages.

    Raises
    ------
    ParameterError
        *file* is not a ``.toml`` path, exists (and is not an unedited template) or cannot be
        written there; *source* is not a valid study.
    """
    target = Path(file)
    if target.suffix != ".toml":
        raise ParameterError(f"{option} must be a .toml file, got {str(file)!r}")
    check_output_file(target, option=option, ours=written_here)
    if source is None:
        text = study_template(name=_name_for(target))
    else:
        study = load_study(source)
        text = study_template(
            study, name=_name_for(target), source_text=Path(source).read_text(encoding="utf-8")
        )
    atomic_write_text(target, text)
    return target
