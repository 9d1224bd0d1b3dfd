"""Units, notes and CHOICE comments of a study file, and the parameter tables built on them."""

from __future__ import annotations

from workbench.report.parameters import parameters
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides
from workbench.study.text import describe_study, find_study_file, parse_annotations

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
