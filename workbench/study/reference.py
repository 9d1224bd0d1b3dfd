"""The study schema as documentation: every field with its type, unit, range, default, meaning.

:func:`field_docs` walks :class:`workbench.study.model.Study` (its pydantic fields, their
``description`` and the ``unit`` in ``json_schema_extra``, see
:func:`workbench.study.fields.unit`) into one :class:`FieldDoc` per field. The study-file
reference of the documentation and ``workbench new`` are both generated from it, so neither is
written by hand.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from typing import Any, Literal

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from workbench.study.fields import StudyModel
from workbench.study.model import Study

__all__ = ["NAME", "REQUIRED", "FieldDoc", "field_docs", "section_of", "sections", "undocumented"]

#: The placeholder of a table's own name in a dotted path (``scenarios.<name>.duration``).
NAME = "<name>"


@dataclass(frozen=True)
class FieldDoc:
    """One field of the study schema, as the reference shows it.

    Attributes
    ----------
    path : str
        Dotted path, e.g. ``beam.patches.actuator.start``; ``<name>`` stands for the key of a
        named table (``scenarios.<name>.duration``), ``[]`` for an entry of an array of tables
        (``sweeps[].param``).
    type : str
        The TOML type, in words (``number``, ``one of "top", "bottom"``, ...).
    unit : str or None
        The unit (``"-"``: dimensionless or not a quantity); None for a field holding a section.
    range : str
        The allowed range (``> 0``, ``1 to 5000``), empty when any value of the type is allowed.
    default : Any
        The default value, or :data:`REQUIRED` when the field must be given.
    description : str
        What the field means.
    section : bool
        True when the field holds a whole section (a table, or tables).
    """

    path: str
    type: str
    unit: str | None
    range: str
    default: Any
    description: str
    section: bool

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def table(self) -> str:
        """The TOML table the field sits in (``beam.patches.actuator``), "" at the top."""
        return self.path.rpartition(".")[0]

    @property
    def key(self) -> str:
        return self.path.rpartition(".")[2]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a field that must be given.
REQUIRED: Any = _Required()


def _args(annotation: Any) -> tuple[Any, ...]:
    return typing.get_args(annotation)


def _strip(annotation: Any) -> tuple[Any, bool]:
    """*annotation* without ``Annotated`` and ``| None``; and whether None was allowed."""
    optional = False
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation = _args(annotation)[0]
        elif origin in (typing.Union, types.UnionType) and type(None) in _args(annotation):
            optional = True
            rest = [a for a in _args(annotation) if a is not type(None)]
            annotation = rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]  # noqa: UP007
        else:
            return annotation, optional


def _words(annotation: Any) -> str:
    annotation, optional = _strip(annotation)
    origin = typing.get_origin(annotation)
    if origin is Literal:
        values = [f'"{v}"' for v in _args(annotation)]
        text = values[0] if len(values) == 1 else "one of " + ", ".join(values)
    elif origin in (typing.Union, types.UnionType):
        text = " or ".join(_words(a) for a in _args(annotation))
    elif origin is tuple:
        items = _args(annotation)
        if len(items) == 2 and items[1] is not Ellipsis:
            text = f"[{_words(items[0])}, {_words(items[1])}] (an array of two)"
        else:
            inner = _words(items[0])
            plural = {
                "number": "numbers",
                "table": "tables",
                "array of numbers": "arrays of numbers",
            }
            text = f"array of {plural.get(inner, inner)}"
    elif origin is dict:
        key, value = _args(annotation)
        key_words = _words(key)
        value_words = _words(value)
        if key_words == "text":
            text = f"{value_words}s by name"
        else:
            text = f"table: key {key_words}, value {value_words}"
    elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
        text = "table"
    else:
        text = {float: "number", int: "integer", bool: "boolean", str: "text"}.get(
            annotation, getattr(annotation, "__name__", str(annotation))
        )
    return text + " (optional)" if optional else text


def _number(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _range(info: FieldInfo) -> str:
    parts: list[str] = []
    bare, _ = _strip(info.annotation)
    things = "characters" if bare is str else "entries"
    metadata = list(info.metadata)
    _, *extra = _args(info.annotation) if typing.get_origin(info.annotation) else (None,)
    for item in metadata + [m for m in extra if not isinstance(m, type)]:
        for name, symbol in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            value = getattr(item, name, None)
            if isinstance(item, at.Ge | at.Gt | at.Le | at.Lt) and value is not None:
                parts.append(f"{symbol} {_number(value)}")
        if isinstance(item, at.MinLen):
            parts.append(f"at least {item.min_length} {things}")
        if isinstance(item, at.MaxLen):
            parts.append(f"at most {item.max_length} {things}")
        pattern = getattr(item, "pattern", None)
        if pattern:
            parts.append(f"matches {pattern}")
        longest = getattr(item, "max_length", None)
        if longest and not isinstance(item, at.MaxLen):
            parts.append(f"at most {longest} characters")
    return ", ".join(dict.fromkeys(parts))


def _plain(value: Any) -> Any:
    """*value* as TOML holds it: tuples as lists, sections as dicts."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _default(info: FieldInfo) -> Any:
    if info.default_factory is not None:
        return _plain(info.default_factory())  # type: ignore[call-arg]
    if info.default is PydanticUndefined:
        return REQUIRED
    return _plain(info.default)


def section_of(annotation: Any) -> tuple[type[StudyModel] | None, str]:
    """The section model a field holds, and how its path continues ("", ".<name>", "[]")."""
    bare, _ = _strip(annotation)
    origin = typing.get_origin(bare)
    if isinstance(bare, type) and issubclass(bare, StudyModel):
        return bare, ""
    if origin is dict:
        value, _ = _strip(_args(bare)[1])
        if isinstance(value, type) and issubclass(value, StudyModel):
            return value, "." + NAME
    if origin is tuple:
        item, _ = _strip(_args(bare)[0])
        if isinstance(item, type) and issubclass(item, StudyModel):
            return item, "[]"
    return None, ""


def field_docs(model: type[StudyModel] = Study, prefix: str = "") -> list[FieldDoc]:
    """Every field of *model* and of its sections, depth first, in declaration order.

    Examples
    --------
    >>> from workbench.study.reference import field_docs
    >>> doc = next(d for d in field_docs() if d.path == "beam.length")
    >>> doc.unit, doc.range, doc.required
    ('m', '> 0', True)
    """
    docs: list[FieldDoc] = []
    for name, info in model.model_fields.items():
        path = f"{prefix}{name}"
        inner, tail = section_of(info.annotation)
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        unit = extra.get("unit")
        docs.append(
            FieldDoc(
                path=path,
                type=_words(info.annotation),
                unit=None if inner is not None and unit is None else unit,  # type: ignore[arg-type]
                range=_range(info),
                default=_default(info),
                description=info.description or "",
                section=inner is not None,
            )
        )
        if inner is not None:
            docs.extend(field_docs(inner, f"{path}{tail}."))
    return docs


def sections(model: type[StudyModel] = Study) -> dict[str, str]:
    """Dotted table path -> the docstring's first paragraph of the section model there."""
    out: dict[str, str] = {}
    for name, info in model.model_fields.items():
        inner, tail = section_of(info.annotation)
        if inner is None:
            continue
        text = (inner.__doc__ or "").strip().split("\n\n")[0]
        out[f"{name}{tail}"] = " ".join(text.split())
        for sub, doc in sections(inner).items():
            out[f"{name}{tail}.{sub}"] = doc
    return out


def undocumented(model: type[StudyModel] = Study) -> list[str]:
    """Paths of *model*'s fields lacking a description, or (leaf fields) a unit.

    Examples
    --------
    >>> from workbench.study.reference import undocumented
    >>> undocumented()
    []
    """
    return [
        d.path
        for d in field_docs(model)
        if not d.description.strip() or (not d.section and not (d.unit or "").strip())
    ]
