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


# The committed box bound was certified on another machine. The float search behind each
# sub-box certificate (CLARABEL/SCS for the dissipation multipliers, LAPACK for the l1 norms)
# returns answers that differ across CPUs and BLAS builds in their last digits, and it stops
# re-solving the multipliers once a round improves the peak by less than 1e-4 relative
# (``workbench.worstcase.certify.adaptive.claim``), so two machines may stop in different
# rounds and propose different floats to the exact re-check; both certificates are valid.
# Across machines the re-certified bound is therefore compared with the committed one to 1e-3
# relative, ten times that stopping rule (measured: 2.3e-5 between two machines). On one
# machine the computation is deterministic, and that is asserted bit for bit.
CROSS_MACHINE_REL = 1e-3

RECERTIFY = """
import json, sys
from workbench.design.redesign import load_redesign
from workbench.study.model import load_study
from workbench.worstcase.certify.box.subbox import certify_sub_box
box, c, pieces, start = json.loads(sys.argv[1])
redesign = load_redesign(load_study())
got = [certify_sub_box((redesign, box, "mrac_smc", (c,), pieces, start)) for _ in range(2)]
print(json.dumps([[r["certified"], r["bound"].hex()] for r in got]))
"""


def _inside(scales: dict[str, float], box: dict[str, list[float]]) -> bool:
    return all(lo <= scales[a] <= hi for a, (lo, hi) in box.items())


def test_committed_box_bound_covers_the_box_and_its_worst_leaf_recertifies() -> None:
    """The saved robustness claim, re-checked: the leaves tile the box exactly, the bound is the
    largest leaf's and above every peak found in the box, and the worst leaf certifies again
    (its exact/ball re-check passes), above every peak found in it, close to the committed
    number and bit for bit the same in this process and in a fresh one."""
    import itertools
    import json
    import subprocess
    import sys

    from workbench.design.evaluate import worst_case
    from workbench.design.robust import _plant
    from workbench.worstcase.certify.box.cells import SubBox, tiles
    from workbench.worstcase.certify.box.subbox import certify_sub_box

    study = load_study()
    data = result_step(study=study).data
    redesign = load_redesign(study)
    box = data["robust"]["bound"]
    worst = max(box["leaves"], key=lambda leaf: leaf["bound"])
    pieces = bool(box["storage_pieces"])  # the worst leaf's own task: factor, storage, start
    c = float(box["factor"]["c"])
    fresh = subprocess.Popen(  # a fresh process re-certifies the worst leaf twice, meanwhile
        [sys.executable, "-c", RECERTIFY, json.dumps([worst["box"], c, pieces, worst["start"]])],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert data["robust"]["certified"] is True and box["certified"] is True
        whole = SubBox.of(data["robust"]["box"])
        assert whole == SubBox.of(redesign.uncertainty.model_dump())
        leaves = [SubBox.of(leaf["box"]) for leaf in box["leaves"]]
        assert tiles(leaves, whole)
        assert box["bound"] == max(leaf["bound"] for leaf in box["leaves"])
        assert box["largest_found"] <= box["bound"]
        for plant in data["robust"]["plants"]:  # each saved peak lies under its leaves' bounds
            holding = [leaf for leaf in box["leaves"] if _inside(plant["scales"], leaf["box"])]
            assert holding and all(leaf["bound"] >= plant["found"] for leaf in holding)
        again = certify_sub_box((redesign, worst["box"], "mrac_smc", (c,), pieces, worst["start"]))
        assert again["certified"]  # certified means the exact/ball re-check passed
        assert again["box"] == worst["box"]
        assert again["bound"] == pytest.approx(worst["bound"], rel=CROSS_MACHINE_REL)
        for corner in itertools.product(*worst["box"].values()):  # peaks found in the leaf
            scales = dict(zip(worst["box"], corner, strict=True))
            found = worst_case(redesign, budget=1, plant=_plant(redesign, scales))["found"]
            assert 0 < found <= again["bound"]
        out, err = fresh.communicate(timeout=600)
    finally:
        fresh.kill()
    assert fresh.returncode == 0, err
    assert json.loads(out) == [[True, again["bound"].hex()]] * 2
