"""Every study field documents its meaning and unit (the study reference is generated from it)."""

from __future__ import annotations

import tomllib

from pydantic import Field

from workbench.study.fields import StudyModel, unit
from workbench.study.model import DEFAULT_STUDY, Study
from workbench.study.reference import NAME, REQUIRED, field_docs, sections, undocumented


def test_every_field_has_a_description_and_every_leaf_a_unit() -> None:
    assert undocumented(Study) == []


def test_a_field_without_unit_or_description_is_reported() -> None:
    class Inner(StudyModel):
        """An inner section."""

        ok: float = Field(description="Documented.", json_schema_extra=unit("m"))
        no_unit: float = Field(description="No unit.")
        no_text: float = Field(json_schema_extra=unit("s"))

    class Outer(StudyModel):
        """An outer section."""

        inner: Inner
        plain: int = 1

    assert undocumented(Outer) == ["inner", "inner.no_unit", "inner.no_text", "plain"]


def test_every_section_model_has_a_docstring() -> None:
    described = sections(Study)
    tables = {d.path for d in field_docs() if d.section}
    keyed = {
        p + "." + NAME if p == "scenarios" else p + "[]" if p == "sweeps" else p for p in tables
    }
    assert keyed == set(described)
    assert all(text.strip() for text in described.values())


def _paths(raw: dict, prefix: str = "") -> set[str]:
    out: set[str] = set()
    for key, value in raw.items():
        if prefix == "scenarios.":
            key = NAME
        path = prefix + key
        if path == "design.ranges":  # a leaf: parameter -> [low, high]
            out.add(path)
        elif path == "sweeps":
            out.add(path)
            for entry in value:
                out |= _paths(entry, "sweeps[].")
        elif isinstance(value, dict):
            out.add(path)
            out |= _paths(value, path + ".")
        else:
            out.add(path)
    return out


def test_the_reference_covers_every_key_of_the_paper_study() -> None:
    raw = tomllib.loads(DEFAULT_STUDY.read_text(encoding="utf-8"))
    documented = {d.path for d in field_docs()}
    assert _paths(raw) <= documented | set(sections())


def test_types_ranges_and_defaults_come_from_the_schema() -> None:
    docs = {d.path: d for d in field_docs()}
    length = docs["beam.length"]
    assert (length.type, length.unit, length.range, length.default) == (
        "number",
        "m",
        "> 0",
        REQUIRED,
    )
    damping = docs["plant.damping_ratio"]
    assert (damping.unit, damping.range, damping.default) == ("-", ">= 0, < 1", 0.01)
    assert docs["beam.patches.actuator.face"].type == 'one of "top", "bottom"'
    assert docs["uncertainty.kp_scale"].default == [0.8, 1.2]
    assert docs["scenarios"].section and docs["scenarios"].unit is None
    assert docs["scenarios.<name>.duration"].unit == "s"
