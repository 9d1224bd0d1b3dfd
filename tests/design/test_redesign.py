"""The committed redesign as ``workbench run`` uses it: steps, and errors naming the field."""

from __future__ import annotations

import pytest

from workbench.design.redesign import files, load_redesign, result_step
from workbench.errors import ParameterError
from workbench.pipeline.run import redesign_steps as steps
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides


def test_default_study_names_its_redesign() -> None:
    study = load_study()
    found = files(study)
    assert found is not None
    assert found[0] == DEFAULT_STUDY.parent / "paper-redesign.toml"
    assert found[1] == DEFAULT_STUDY.parent / "paper-redesign.json"
    names = [s.name for s in steps(study)]
    assert names == ["redesign-result", "redesign-claims", "redesign-bound", "redesign-scenarios"]
    assert all(s.group == "redesign" for s in steps(study))


def test_committed_redesign_loads_and_is_strictly_spr() -> None:
    from workbench.design.margin import design_margin

    redesign = load_redesign(load_study())
    assert redesign.name == "paper-redesign"
    assert redesign.design.redesign is None  # it does not point at itself
    margin = design_margin(redesign.mrac)
    assert margin.margin is not None and margin.margin >= redesign.design.kyp_margin_min


def test_committed_result_matches_the_committed_study() -> None:
    from workbench.design.space import current

    study = load_study()
    data = result_step(study=study).data
    redesign = load_redesign(study)
    got = current(redesign)
    for key in ("p0", "zeta_m", "lam", "eta", "a"):
        assert got[key] == pytest.approx(data["chosen"]["parameters"][key], rel=1e-12)
    assert data["redesign_hash"] == redesign.hash
    assert len(data["pareto"]) >= 5


def test_missing_redesign_file_names_the_field() -> None:
    study = with_overrides(load_study(), {"design.redesign": "no-such-redesign.toml"})
    with pytest.raises(ParameterError, match=r"^design\.redesign must be an existing study file"):
        load_redesign(study)


def test_a_study_without_a_redesign_has_no_steps() -> None:
    study = with_overrides(load_study(), {"design.redesign": None})
    assert steps(study) == []


def test_committed_box_bound_covers_the_box_and_its_worst_leaf_recertifies() -> None:
    """The saved robustness claim, re-checked: the leaves tile the box exactly, the bound is the
    largest leaf's and above every peak found in the box, and the worst leaf certifies again."""
    from workbench.worstcase.certify.box.subbox import SubBox, certify_sub_box, tiles

    study = load_study()
    data = result_step(study=study).data
    redesign = load_redesign(study)
    box = data["robust"]["bound"]
    assert data["robust"]["certified"] is True and box["certified"] is True
    whole = SubBox.of(data["robust"]["box"])
    assert whole == SubBox.of(redesign.uncertainty.model_dump())
    leaves = [SubBox.of(leaf["box"]) for leaf in box["leaves"]]
    assert tiles(leaves, whole)
    assert box["bound"] == max(leaf["bound"] for leaf in box["leaves"])
    assert box["largest_found"] <= box["bound"]
    worst = max(box["leaves"], key=lambda leaf: leaf["bound"])
    again = certify_sub_box((redesign, worst["box"], "mrac_smc", (1.0,)))
    assert again["certified"] and again["bound"] == pytest.approx(worst["bound"], rel=1e-9)
