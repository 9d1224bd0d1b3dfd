"""One-line messages for a study that pydantic rejects: the dotted field, the rule, the value.

:func:`first_error` turns the first error of a :class:`pydantic.ValidationError` into the
message of a :class:`~workbench.errors.ParameterError` (allowed keys and a did-you-mean for an
unknown key, the range for a number out of it).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ValidationError

from workbench.errors import describe, did_you_mean


def _annotation_at(root: type[BaseModel], loc: tuple[Any, ...]) -> Any:
    """The type annotation reached by following *loc* from *root* (None if unknown)."""
    node: Any = root
    for key in loc:
        if isinstance(node, type) and issubclass(node, BaseModel):
            field = node.model_fields.get(str(key))
            if field is None:
                return None
            node = field.annotation
        elif getattr(node, "__origin__", None) is dict:
            node = node.__args__[1]
        elif getattr(node, "__origin__", None) is tuple:
            node = node.__args__[0]
        else:
            return None
        args = getattr(node, "__args__", ())
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if models and getattr(node, "__origin__", None) not in (dict, tuple):
            node = models[0]  # Optional[Model] -> Model
    return node


def _range_at(root: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """The range constraints of the field at *loc*, e.g. ``" > 0"`` (empty if none)."""
    parent = _annotation_at(root, loc[:-1])
    if not loc or not (isinstance(parent, type) and issubclass(parent, BaseModel)):
        return ""
    field = parent.model_fields.get(str(loc[-1]))
    symbols = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    parts = []
    for item in getattr(field, "metadata", ()):
        for attr, symbol in symbols.items():
            bound = getattr(item, attr, None)
            if bound is not None:
                parts.append(f"{symbol} {bound}")
    return (" " + " and ".join(parts)) if parts else ""


def _fields_at(root: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """Field names of the table reached by *loc* (for did-you-mean on unknown keys)."""
    node = _annotation_at(root, loc)
    if isinstance(node, type) and issubclass(node, BaseModel):
        return list(node.model_fields)
    return []


def _dotted(loc: tuple[Any, ...]) -> str:
    """``("mrac", "theta0", 1)`` -> ``"mrac.theta0[1]"``."""
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def first_error(exc: ValidationError, root: type[BaseModel]) -> str:
    """The one-line message of the first error of *exc*, raised validating the model *root*.

    Parameters
    ----------
    exc : ValidationError
        What ``root.model_validate`` raised.
    root : type of BaseModel
        The validated model (:class:`workbench.study.model.Study`): field paths are followed from
        it.

    Returns
    -------
    str
        ``"<dotted.field> <rule>, got <value>"`` (or the allowed keys of an unknown key).
    """
    err = exc.errors()[0]
    loc = tuple(err.get("loc", ()))
    path = _dotted(loc) or "study"
    if loc and loc[-1] == "[key]":  # a table key that must be a name
        loc = loc[:-1]
        path = f"every key of {_dotted(loc[:-1])} (here {str(loc[-1])!r})"
    kind = err.get("type", "")
    ctx = err.get("ctx", {}) or {}
    given = err.get("input")
    if kind == "extra_forbidden":
        parent, key = loc[:-1], str(loc[-1])
        allowed = _fields_at(root, parent)
        where = ".".join(str(p) for p in parent) or "the study file"
        return (
            f"{path} is not a known key of {where}; allowed keys: {', '.join(allowed)}"
            + did_you_mean(key, allowed)
        )
    if kind == "missing":
        return f"{path} is required but missing"
    if kind == "value_error":  # a validator's own one-line message, which names the field
        return str(err.get("msg", "")).removeprefix("Value error, ")
    templates = {
        "greater_than": "must be > {gt}",
        "greater_than_equal": "must be >= {ge}",
        "less_than": "must be < {lt}",
        "less_than_equal": "must be <= {le}",
        "int_type": "must be an integer",
        "int_parsing": "must be an integer",
        "int_from_float": "must be an integer",
        "float_type": "must be a number",
        "float_parsing": "must be a number",
        "finite_number": "must be a finite number",
        "bool_type": "must be true or false",
        "bool_parsing": "must be true or false",
        "string_type": "must be a string",
        "string_too_short": "must be a non-empty string",
        "string_pattern_mismatch": (
            "must be a name of letters, digits, '_', '.', '-' starting with a letter or digit"
        ),
        "string_too_long": "must have at most {max_length} characters",
        "too_long": "must have at most {max_length} entries",
        "literal_error": "must be one of {expected}",
        "tuple_type": "must be an array",
        "dict_type": "must be a table",
        "model_type": "must be a table",
        "too_short": "must have at least {min_length} entries",
    }
    template = templates.get(kind)
    if template is None:
        return f"{path} is invalid: {err.get('msg', kind)}, got {describe(given)}"
    try:
        text = template.format(**ctx)
    except (KeyError, IndexError):
        text = template
    if kind == "finite_number":
        text += _range_at(root, loc)
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        kind_of = "an integer" if _annotation_at(root, loc) is int else "a number"
        text = text.replace("must be", f"must be {kind_of}")
    return f"{path} {text}, got {describe(given)}"
