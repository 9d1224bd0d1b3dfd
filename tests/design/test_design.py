"""``workbench design`` end to end on a tiny study and search budget (the machinery, not the paper).

The tiny study keeps the paper's plant and controller but one 4 s scenario, a 2 s worst-case
horizon, no JIT compilation, and two free parameters. The module's design runs without a
certifier (as in a build that has none): the search ranks by the found peak and every bound is
null with its reason. ``test_certified_design_recertifies_every_pareto_point`` (marked slow)
takes the design with the certifier (``workbench design``, computed once per session and shared
with the resume test of test_journal.py, see conftest.py) and re-certifies each Pareto point
independently.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from workbench.commands.cli import main
from workbench.design import bound as bound_module
from workbench.design.bound import certified_bound
from workbench.design.evaluate import control_effort
from workbench.design.margin import design_margin
from workbench.design.retune import retune
from workbench.design.space import apply, current
from workbench.design.studyfile import dump_toml
from workbench.errors import ParameterError
from workbench.study.model import load_study, study_from_dict
from workbench.worstcase.problem import build_problem

from .shared_design import Designed


def tiny_raw(**ranges: list[float]) -> dict[str, Any]:
    raw = load_study().model_dump(mode="python")
    fig2 = raw["scenarios"]["fig2"]
    fig2.update(duration=4.0, control_on=1.0)
    fig2["excitation"].update(stop=1.0)
    raw["scenarios"] = {"fig2": fig2}
    raw["sweeps"] = ()
    raw["study"]["name"] = "tiny"
    raw["simulation"]["jit"] = False
    raw["worstcase"]["horizon"] = 2.0
    raw["design"].update(
        budget=8,
        kyp_margin_min=1e-3,
        redesign=None,
        result=None,
        ranges=ranges or {"p0": [0.3, 0.8], "eta": [0.5, 3.0]},
    )
    return raw


@pytest.fixture(scope="module")
def designed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path, Any]:
    study = study_from_dict(tiny_raw())
    out = tmp_path_factory.mktemp("design") / "tiny-redesign.toml"
    with pytest.MonkeyPatch.context() as mp:  # a build without certifiers (forked workers too)
        mp.setattr(bound_module, "_module", lambda name: None)
        result = retune(study=study, out=out, workers=2)
    return study, out, result


def test_contract_keys(designed: tuple[Any, Path, Any]) -> None:
    _, out, result = designed
    d = result.data
    assert len(d["pareto"]) >= 5
    for p in d["pareto"]:
        for key in ("parameters", "bound", "found", "kyp_margin", "control_peak_v", "control_rms"):
            assert key in p
        assert p["kyp_margin"] >= 1e-3 and p["control_peak_v"] <= d["limits"]["control_peak_v"]
    assert d["limits"]["control_peak_v"] == 10.0
    assert set(d["robust"]) >= {"box", "certified", "worst_plant"}
    assert d["robust"]["kyp"]["certified"] is True
    box = d["robust"]["bound"]  # a build without certifiers certifies no box either
    assert box["certified"] is False and box["bound"] is None and box["certificates"] == 0
    assert "no adaptive certifier" in box["reason"]
    assert d["paper"]["kyp_margin"] is None  # the paper's design is on the SPR boundary
    assert json.loads(out.with_suffix(".json").read_text())["chosen"] == d["chosen"]


def test_written_study_reloads_and_reproduces_the_figures(designed: tuple[Any, Path, Any]) -> None:
    study, out, result = designed
    chosen = result.data["chosen"]
    # the header says what the file is, with the design result's provenance
    assert out.read_text().startswith(f"# The redesign of the study {study.name!r}")
    assert result.meta["created"] in out.read_text().split("\n[")[0]
    again = load_study(out)
    assert again.name == "tiny-redesign"
    got = current(again)
    for key, value in chosen["parameters"].items():
        if key not in ("gamma_scale", "theta0_scale"):
            assert got[key] == pytest.approx(value, rel=1e-12), key
    effort = control_effort(again)
    assert effort["control_peak_v"] == pytest.approx(chosen["control_peak_v"], rel=1e-9)
    assert effort["control_rms"] == pytest.approx(chosen["control_rms"], rel=1e-9)
    assert design_margin(again.mrac).margin == pytest.approx(chosen["kyp_margin"], rel=1e-6)
    assert "# design: workbench design" in out.read_text()


def test_without_a_certifier_every_bound_is_null_with_the_reason(
    designed: tuple[Any, Path, Any],
) -> None:
    d = designed[2].data
    assert d["objective_used"].startswith("certified bound of every candidate")
    k = d["ranking"]
    assert k["certified"] == 0 and k["discarded"] == 0 and k["tried"] >= len(d["pareto"])
    for p in [*d["pareto"], d["chosen"], d["paper"]]:
        assert p["bound"] is None and p["certified"] is False
        assert "no certifier" in p["bound_details"]["reason"]


@pytest.mark.slow
def test_certified_design_recertifies_every_pareto_point(
    uninterrupted_design: Callable[[], Designed],
) -> None:
    """The certified design (``workbench design --box-budget 1 --workers 2`` of the tiny study,
    shared with the resume test, conftest.py); each Pareto point is certified again here."""
    designed = uninterrupted_design()
    study = load_study(designed.study_file)
    assert study.hash == study_from_dict(tiny_raw()).hash  # the study this module designs
    d = designed.doc
    box = d["robust"]["bound"]
    assert box["certificates"] == 1 and box["budget"] == 1
    if box["certified"]:
        assert box["bound"] >= box["largest_found"] and box["covered_fraction"] == 1.0
    else:
        assert box["bound"] is None and "budget 1" in box["reason"]
    certified = [p for p in d["pareto"] if p["bound"] is not None]
    assert certified, "no Pareto point was certified"
    assert d["chosen"]["bound"] == min(p["bound"] for p in certified)
    assert d["chosen"]["bound"] == d["ranking"]["best_bound"]
    for p in d["pareto"]:
        if p["bound"] is None and "cannot be the best" in p["bound_details"]["reason"]:
            # not certified, soundly: a found peak is a lower bound on the worst peak
            assert p["found"] > d["chosen"]["bound"]
            continue
        s = apply(study, p["parameters"])
        cert = certified_bound(build_problem(s, controller="mrac_smc", jit=False))
        assert cert.certified == p["certified"]
        if p["bound"] is not None:
            assert cert.bound == pytest.approx(p["bound"], rel=1e-9)
            assert p["found"] <= p["bound"]


def test_chosen_is_the_best_feasible_pareto_point(designed: tuple[Any, Path, Any]) -> None:
    d = designed[2].data
    values = [p["found"] for p in d["pareto"] if p["feasible"]]
    # the chosen point's found peak is re-searched with the gradient method (it can only grow),
    # the ranking used the one-simulation value
    assert d["chosen"]["parameters"] in [p["parameters"] for p in d["pareto"]]
    ranked = min(d["pareto"], key=lambda p: p["objective"])
    assert ranked["parameters"] == d["chosen"]["parameters"]
    assert min(values) <= d["chosen"]["found"]


def test_infeasible_margin_is_a_one_line_error_naming_the_constraint(tmp_path: Path) -> None:
    study = study_from_dict(tiny_raw(p0=[1.5, 3.0]))  # p0 > 2 zeta_m omega_m = 1: never SPR
    out = tmp_path / "never.toml"
    with pytest.raises(ParameterError, match=r"^design\.kyp_margin_min must be reachable"):
        retune(study=study, out=out)
    assert not out.exists()


def test_cli_infeasible_exits_2_without_output(tmp_path: Path, capsys) -> None:
    raw = tiny_raw(p0=[1.5, 3.0])
    file = tmp_path / "never-study.toml"
    file.write_text(dump_toml(study_from_dict(raw), {}))
    tomllib.loads(file.read_text())
    out = tmp_path / "never.toml"
    assert main(["design", str(file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "design.kyp_margin_min" in err and "Traceback" not in err
    assert not out.exists() and not out.with_suffix(".json").exists()
