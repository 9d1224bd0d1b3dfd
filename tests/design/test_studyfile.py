"""The redesigned study file: the input's text, new values commented, loads back."""

from __future__ import annotations

import tomllib

from workbench.design.studyfile import dump_toml, redesign_text, rewrite
from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict, with_overrides


def test_rewrite_keeps_comments_and_sets_values() -> None:
    text = DEFAULT_STUDY.read_text()
    changes = {"mrac.p0": 0.5, "smc.eta": 2.5, "scenarios.fig4.eta": 2.5, "study.name": "x"}
    out = rewrite(text, changes, {k: "test note" for k in changes})
    assert "# CHOICE: 1 % modal damping" in out  # the input's own comments survive
    assert "p0 = 0.5  # design: test note (was 1.0)" in out
    assert "redesign =" not in out and "result =" not in out.split("[design]")[1].split("[")[0]
    s = study_from_dict(tomllib.loads(out))
    assert s.mrac.p0 == 0.5 and s.smc.eta == 2.5 and s.eta_for("fig4") == 2.5
    assert s.eta_for("fig2") == 2.0  # untouched
    assert s.design.redesign is None and s.design.result is None


def test_redesign_text_loads_to_the_same_study_as_the_overrides() -> None:
    study = load_study()
    changes = {"mrac.p0": 0.25, "mrac.reference_den": [1.0, 3.0, 101.0], "study.name": "p-r"}
    text = redesign_text(study, changes, {})
    got = study_from_dict(tomllib.loads(text))
    want = with_overrides(study, {k: v for k, v in changes.items() if k != "study.name"})
    assert got.mrac == want.mrac and got.smc == want.smc and got.scenarios == want.scenarios
    assert got.name == "p-r"


def test_dump_toml_round_trips_a_whole_study() -> None:
    study = load_study()
    again = study_from_dict(tomllib.loads(dump_toml(study, {"mrac.p0": "note"})))
    assert again.model_dump(exclude={"design"}) == study.model_dump(exclude={"design"})
    assert again.design.ranges == study.design.ranges


def test_redesign_header_replaces_the_inputs_opening_comment() -> None:
    from workbench.design.studyfile import redesign_header

    study = load_study()
    meta = {"created": "2026-01-02T03:04:05+00:00", "git_commit": "abc123"}
    header = redesign_header(study, "certified_peak", "certified bound", meta)
    text = redesign_text(study, {"mrac.p0": 0.25, "study.name": "p-r"}, {}, header=header)
    assert text.startswith(header + "\n[study]")
    assert "The default study" not in text  # the input's description of itself is gone
    assert f"The redesign of the study 'paper' (study hash {study.hash})" in " ".join(
        line.lstrip("# ") for line in header.splitlines()
    )
    assert "2026-01-02T03:04:05+00:00" in header and "abc123" in header
    assert all(line.startswith("# ") and len(line) <= 99 for line in header.splitlines())
    assert "# CHOICE: 1 % modal damping" in text  # the other comments stay
    assert study_from_dict(tomllib.loads(text)).mrac.p0 == 0.25


def test_committed_redesign_has_the_header_the_writer_produces() -> None:
    import json

    from workbench.design.studyfile import redesign_header
    from workbench.study.text import with_header

    path = DEFAULT_STUDY.parent / "paper-redesign.toml"
    doc = json.loads(path.with_suffix(".json").read_text())
    study = load_study()
    assert doc["provenance"]["study_hash"] == study.hash
    header = redesign_header(study, doc["objective"], doc["objective_used"], doc["provenance"])
    text = path.read_text()
    assert text.startswith(header + "\n") and with_header(text, header) == text
    # the header is comments only: the hash the design result records is the file's
    assert load_study(path).hash == doc["redesign_hash"]
