"""``study_template``: a complete, commented study generated from the schema."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from workbench.errors import ParameterError
from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict, with_overrides
from workbench.study.reference import NAME, field_docs
from workbench.study.template import (
    DROPPED,
    study_template,
    write_study_template,
    written_here,
)
from workbench.study.text import parse_annotations


def _values_except_name(text: str) -> dict:
    study = study_from_dict(tomllib.loads(text))
    dump = study.model_dump(mode="json")
    dump.pop("study")
    return dump


def test_the_default_template_loads_into_the_papers_values() -> None:
    paper = load_study()
    expected = with_overrides(paper, {path: None for path in DROPPED}).model_dump(mode="json")
    expected.pop("study")
    text = study_template(name="steel")
    assert _values_except_name(text) == expected
    assert tomllib.loads(text)["study"]["name"] == "steel"


def _commented_keys(text: str) -> dict[str, str]:
    """Schema path of every key written (or commented out) -> the comment block above it."""
    table, block, out = "", [], {}
    for line in text.splitlines():
        body = line.removeprefix("# ")
        header = re.fullmatch(r"\[\[?([A-Za-z0-9_.]+)\]\]?", body)
        key = re.fullmatch(r"([A-Za-z0-9_]+) =.*", body)
        if header:
            table, block = header.group(1), []
            parts = table.split(".")
            if parts[0] == "scenarios":
                parts[1] = NAME
            table = ".".join(parts) + ("[]" if body.startswith("[[") else "")
        elif key and table:
            out.setdefault(f"{table}.{key.group(1)}", " ".join(block))
            block = []
        elif line.startswith("#"):
            block.append(line.lstrip("# "))
        else:
            block = []
    return out


def test_every_leaf_key_is_written_with_its_unit_and_meaning() -> None:
    text = study_template(name="steel")
    written = _commented_keys(text)
    assert "\n[design.ranges]\n" in text  # a table of values, written as a table
    for doc in field_docs():
        if doc.section or doc.path == "design.ranges":
            continue
        assert doc.path in written, doc.path
        comment = " ".join(written[doc.path].split())
        assert " ".join(doc.description.split()) in comment, doc.path
        assert f"unit {doc.unit}" in comment, doc.path


def test_every_choice_of_the_papers_file_is_copied() -> None:
    choices = parse_annotations(DEFAULT_STUDY.read_text(encoding="utf-8"))["choices"]
    assert choices
    flat = " ".join(line.lstrip("# ") for line in study_template(name="x").splitlines())
    flat = " ".join(flat.split())
    for choice in choices:
        assert "CHOICE: " + " ".join(choice["text"].split()) in flat


def test_from_copies_another_studys_values(tmp_path: Path) -> None:
    source = DEFAULT_STUDY.parent / "paper-redesign.toml"
    out = write_study_template(tmp_path / "copy.toml", source)
    copied = load_study(out)
    original = load_study(source)
    assert copied.name == "copy"
    assert copied.smc == original.smc and copied.mrac == original.mrac
    assert copied.beam == original.beam and copied.scenarios == original.scenarios


def test_an_existing_file_is_replaced_only_when_it_is_an_unedited_template(tmp_path: Path) -> None:
    out = write_study_template(tmp_path / "mine.toml")
    assert written_here(out)
    write_study_template(out)  # an unedited template may be rewritten
    out.write_text(out.read_text() + "# my note\n")
    assert not written_here(out)
    with pytest.raises(ParameterError, match="FILE must be a new file"):
        write_study_template(out)
    assert out.read_text().endswith("# my note\n")
    foreign = tmp_path / "foreign.toml"
    foreign.write_text("[study]\nname = 'x'\n")
    with pytest.raises(ParameterError, match="FILE must be a new file"):
        write_study_template(foreign)
    with pytest.raises(ParameterError, match=r"FILE must be a \.toml file"):
        write_study_template(tmp_path / "mine.txt")


def test_the_docstring_examples_of_the_schema_and_template_run() -> None:
    import doctest

    import workbench.study.reference as schema
    import workbench.study.template as template
    import workbench.study.text as text

    for module in (schema, template, text):
        outcome = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert outcome.failed == 0, module.__name__
    assert doctest.testmod(template).attempted > 0


def test_a_scenario_name_with_a_dot_stays_one_table() -> None:
    paper = load_study()
    raw = paper.model_dump(mode="json")
    raw["scenarios"] = {"fig.2": raw["scenarios"]["fig2"]}
    raw["sweeps"] = []
    source = study_from_dict(raw)
    text = study_template(source, name="dotted")
    assert '[scenarios."fig.2"]' in text
    assert study_from_dict(tomllib.loads(text)).scenarios == source.scenarios
