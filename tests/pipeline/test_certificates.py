"""The certificate steps of ``workbench run``: which certificates, and that they are the very
ones ``worstcase-bounds`` reads (the same shared and persistent keys)."""

from __future__ import annotations

from typing import Any

import pytest

from workbench.pipeline import certificates, shared
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.certificate import BoundCertificate


def test_each_adaptive_loop_at_the_study_dbar_and_at_the_costly_ones() -> None:
    study = load_study()
    assert study.worstcase.dbar == 1.0 and certificates.COSTLY_DBARS == (1.0, 2.0)
    assert certificates.costly_points(study) == [
        ("mrac", 1.0),
        ("mrac", 2.0),
        ("mrac_smc", 1.0),
        ("mrac_smc", 2.0),
    ]
    assert certificates.costly_points(study, exclude=("mrac_smc",)) == [
        ("mrac", 1.0),
        ("mrac", 2.0),
        ("mrac_smc", 2.0),
    ]
    other = with_overrides(study, {"worstcase.dbar": 0.5})
    assert certificates.costly_points(other, exclude=("mrac_smc",)) == [
        ("mrac", 0.5),
        ("mrac", 1.0),
        ("mrac", 2.0),
        ("mrac_smc", 1.0),
        ("mrac_smc", 2.0),
    ]
    assert certificates.costly_groups(other, exclude=("mrac_smc",)) == [
        ("mrac", (0.5, 1.0, 2.0)),
        ("mrac_smc", (1.0, 2.0)),
    ]
    assert certificates.costly_groups(study, exclude=("mrac",)) == [
        ("mrac", (2.0,)),
        ("mrac_smc", (1.0, 2.0)),
    ]
    assert certificates.step_name("mrac_smc") == "certify-mrac_smc"


def test_the_study_chooses_where_the_region_is_certified_afresh() -> None:
    study = with_overrides(load_study(), {"worstcase.region_certified": [4.0, 0.5, 1.5]})
    assert study.worstcase.region_certified == (0.5, 1.5, 4.0)  # kept in order
    assert certificates.costly_groups(study) == [
        ("mrac", (1.0, 0.5, 1.5, 4.0)),
        ("mrac_smc", (1.0, 0.5, 1.5, 4.0)),
    ]
    none = with_overrides(load_study(), {"worstcase.region_certified": []})
    assert certificates.costly_points(none) == [("mrac", 1.0), ("mrac_smc", 1.0)]


@pytest.mark.parametrize(("controller", "dbars"), [("mrac", [1.0, 2.0]), ("mrac_smc", [2.0])])
def test_a_step_certifies_the_problems_the_bounds_step_reads(
    monkeypatch: pytest.MonkeyPatch, controller: str, dbars: list[float]
) -> None:
    from workbench.worstcase.problem import build_problem

    asked: list[tuple[str, Any]] = []

    def certify(study_hash: str, problem: Any) -> BoundCertificate:
        asked.append((study_hash, problem))
        bound = 0.25 * problem.dbar if problem.dbar < 2 else None
        if bound is None:
            return BoundCertificate.none("windowed_excursion", "no window closes")
        return BoundCertificate(bound=bound, certified=True, method="windowed_excursion")

    monkeypatch.setattr(shared, "certify_shared", certify)
    study = load_study()
    result = certificates.certificate_step(study, controller=controller, dbars=dbars)
    assert [p.dbar for _, p in asked] == dbars
    for (study_hash, problem), dbar in zip(asked, dbars, strict=True):
        # what bound_brackets asks for: the study's problem, its dbar replaced when it differs
        theirs = build_problem(study, controller=controller, objective="peak")
        if dbar != theirs.dbar:
            theirs = theirs.with_dbar(dbar)
        assert study_hash == study.hash
        assert shared.certificate_key(study.hash, problem) == shared.certificate_key(
            study.hash, theirs
        )
        assert shared.persistent_key(problem) == shared.persistent_key(theirs) is not None
    assert result.kind == "bound_certificates" and result.data["controller"] == controller
    rows = result.data["certificates"]
    assert [r["dbar"] for r in rows] == dbars
    assert [r["bound"] for r in rows] == [0.25 * d if d < 2 else None for d in dbars]
    assert [r["certified"] for r in rows] == [d < 2 for d in dbars]
    assert {r["method"] for r in rows} == {"windowed_excursion"}
    assert [r["reason"] for r in rows] == [None if d < 2 else "no window closes" for d in dbars]
