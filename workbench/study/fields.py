"""The building blocks of every study section: the strict, frozen base model and field types.

:class:`StudyModel` is the base of every section of :class:`workbench.study.model.Study` (strict
types, unknown keys rejected, finite numbers only); :data:`Floats`, :data:`Pair` and :data:`Name`
are the field types the sections share.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, StringConstraints

MAX_NAME = 64
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"  # no "..", no hidden names


def list_to_tuple(value: Any) -> Any:
    """A TOML array (a list) as a tuple, anything else unchanged (pydantic then checks it)."""
    return tuple(value) if isinstance(value, list) else value


#: An array of numbers: TOML arrays are lists, every entry is strictly a number.
Floats = Annotated[tuple[float, ...], BeforeValidator(list_to_tuple)]
#: ``[low, high]``: a TOML array of two numbers.
Pair = Annotated[tuple[float, float], BeforeValidator(list_to_tuple)]
#: A name that is also used as a file or folder name.
Name = Annotated[str, StringConstraints(min_length=1, max_length=MAX_NAME, pattern=NAME_PATTERN)]


class StudyModel(BaseModel):
    """Base of every study section: strict types, unknown keys rejected, frozen, finite."""

    # strict: no "0.826" for a number, no true for 1.0, no "yes" for true (ints are numbers);
    # allow_inf_nan=False: every number finite, named in the message
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


def unit(symbol: str) -> dict[str, Any]:
    """The ``json_schema_extra`` of a field measured in *symbol*.

    Every leaf field of a study (a number, a text, a choice) carries a ``description`` and a
    unit: ``Field(..., description="...", json_schema_extra=unit("m"))``. The unit is written
    as in the study files' comments (``m``, ``kg/m^3``, ``N/m^2``, ``s``, ``V``, ``1/s``);
    ``"-"`` marks a dimensionless number and a field that is not a quantity (a name, a choice,
    a flag). Fields that hold a whole section carry a description only. The study-file
    reference (``docs/``) and ``workbench new`` are generated from these.
    """
    return {"unit": symbol}
