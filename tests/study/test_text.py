"""Units, notes and CHOICE comments of a study file, and the parameter tables built on them."""

from __future__ import annotations

import tomllib

from workbench.report.parameters import parameters
from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict, with_overrides
from workbench.study.text import (
    describe_study,
    dump_study,
    find_study_file,
    key_line,
    parse_annotations,
    set_values,
    table_header,
    toml_value,
    with_header,
)

TEXT = """# A study for the test.
# Second line of the preamble.

[study]
name = "t"   # the name

# ---------------------------------------------- Table I: the beam
# Measured by hand. CHOICE: the beam is steel,
# not aluminium. CHOICE: six elements.
[beam]
length = 0.8      # m, L
label = "a # not a comment"  # text, with a hash in the value
# CHOICE: thick enough.
thickness = 1e-3  # m, T
"""


def test_trailing_comments_are_units_and_choices_keep_their_place() -> None:
    got = parse_annotations(TEXT)
    assert got["fields"] == {
        "study.name": "the name",
        "beam.length": "m, L",
        "beam.label": "text, with a hash in the value",
        "beam.thickness": "m, T",
    }
    assert got["sections"] == {"beam": "Table I: the beam"}
    assert got["preamble"] == "A study for the test. Second line of the preamble."
    assert got["notes"] == [{"section": "beam", "field": None, "text": "Measured by hand."}]
    assert got["choices"] == [
        {"section": "beam", "field": None, "text": "the beam is steel, not aluminium."},
        {"section": "beam", "field": None, "text": "six elements."},
        {"section": "beam", "field": "thickness", "text": "thick enough."},
    ]


def test_the_default_study_file_is_found_and_its_choices_surface() -> None:
    study = load_study()
    assert find_study_file(study) == (DEFAULT_STUDY.resolve(), True)
    changed = with_overrides(study, {"smc.eta": 0.25})
    assert find_study_file(changed) == (DEFAULT_STUDY.resolve(), False)
    info = describe_study(study)
    assert info["fields"]["beam.length"].startswith("m")
    assert any("modal damping" in c["text"] for c in info["choices"])


def test_parameter_tables_hold_tables_i_ii_controller_and_scenarios() -> None:
    study = load_study()
    manifest = {"study_dump": study.model_dump(mode="json"), "study_file": describe_study(study)}
    ctx = parameters(manifest)
    table1 = next(g for g in ctx["groups"] if g["id"] == "table1")
    assert {"field": "beam.length", "name": "length", "value": "0.826", "note": "m, L"} in table1[
        "rows"
    ]
    rows = {r["name"]: r for r in ctx["patches"]["rows"]}
    assert rows["width"]["actuator"] == "0.033274" and rows["width"]["sensor"] == "0.007"
    mrac = next(g for g in ctx["groups"] if g["id"] == "mrac")
    assert any(
        r["field"] == "mrac.gamma" and r["value"] == "[18, 10, 10, 10]" for r in mrac["rows"]
    )
    assert [s["name"] for s in ctx["scenarios"]] == list(study.scenarios)
    assert ctx["scenarios"][0]["eta"] == "2"
    assert len(ctx["choices"]) >= 5 and all(c["where"] for c in ctx["choices"])


def test_lines_are_read_once_for_tables_keys_and_comments() -> None:
    assert table_header("  [beam.patches]  # the wafers") == "beam.patches"
    assert table_header("[[sweeps]]") is None and table_header("# [beam]") is None
    assert key_line('  label = "a # b"  # text') == ("  ", "label", " = ", '"a # b"  # text')
    assert key_line("# length = 1.0") is None and key_line("[beam]") is None


def test_set_values_rewrites_in_place_and_keeps_every_comment() -> None:
    def comment(path: str, old: str | None) -> str:
        return f"set {path}" + ("" if old is None else f" (was {old})")

    values = {"beam.length": 0.9, "beam.label": "b", "beam.width": 0.02, "smc.eta": 2}
    out = set_values(TEXT, values, comment, drop=("beam.thickness",))
    lines = out.splitlines()
    assert "length = 0.9  # set beam.length (was 0.8)" in lines
    assert 'label = "b"  # set beam.label (was "a # not a comment")' in lines
    assert lines[-3:] == ["", "[smc]", "eta = 2  # set smc.eta"]  # a new table at the end
    # a key new to its table goes after the table's last key (the dropped one is gone)
    assert lines[lines.index("width = 0.02  # set beam.width") - 1].startswith("label = ")
    assert "thickness" not in out
    assert [x for x in TEXT.splitlines() if x.startswith("#")] == [
        x for x in lines if x.startswith("#")
    ]  # every comment line stays, in its order
    assert tomllib.loads(out) == {
        "study": {"name": "t"},
        "beam": {"length": 0.9, "label": "b", "width": 0.02},
        "smc": {"eta": 2},
    }
    assert set_values(TEXT, {}, comment) == TEXT  # nothing to set: the same text


def test_toml_values_and_a_dumped_study_load_back() -> None:
    assert toml_value([1, 2.0, "x", True]) == '[1, 2.0, "x", true]'
    assert toml_value({"kind": "sine", "noise": None}) == '{ kind = "sine" }'
    study = load_study()
    text = dump_study(study, {"mrac.p0": "a note"}, drop=("design.redesign",))
    assert "p0 = 1.0  # a note" in text.splitlines() and "redesign =" not in text
    again = study_from_dict(tomllib.loads(text))
    assert again.model_dump(exclude={"design"}) == study.model_dump(exclude={"design"})


def test_with_header_replaces_only_the_opening_comment() -> None:
    out = with_header(TEXT, "# New header.\n")
    assert out.startswith("# New header.\n\n[study]\n") and "Second line" not in out
    assert out.endswith(TEXT.split("\n\n", 1)[1])
