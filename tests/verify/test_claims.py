"""workbench prove: every claim, the paper's verdicts, JSON, text, CLI, bad input, figure."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workbench.commands.cli import main
from workbench.commands.prove import format_text
from workbench.figures.spr_region import spr_region_figure
from workbench.results.record import Result
from workbench.study.model import DEFAULT_STUDY, load_study
from workbench.verify.claims import check_claims

REQUIRED = (
    "matching",
    "error-model",
    "kyp-as-printed",
    "kyp-rel-deg-2",
    "spr",
    "lyapunov-decrease",
)
KEYS = ("id", "equation", "statement", "verdict", "margin", "method", "evidence")


@pytest.fixture(scope="module")
def result() -> Result:
    return check_claims(study=load_study())


def by_id(result: Result) -> dict[str, dict]:
    return {c["id"]: c for c in result.data["claims"]}


def test_contract(result: Result) -> None:
    claims = by_id(result)
    for ident in (*REQUIRED, "smc-gain"):
        assert ident in claims
    for c in claims.values():
        assert tuple(k for k in KEYS if k in c) == KEYS
        assert c["verdict"] in ("holds", "fails", "inconclusive")
    json.dumps(result.document(), allow_nan=False)


def test_paper_verdicts(result: Result) -> None:
    """The findings, each backed by an independent test elsewhere in tests/."""
    v = {k: c["verdict"] for k, c in by_id(result).items()}
    assert v["matching"] == "holds"
    assert v["matching-as-printed"] == "fails"  # eq 21 prints B_c = [B_p; 0; 0]
    assert v["error-model"] == "holds"
    assert v["kyp-as-printed"] == "fails"  # P_c Bbar_c = C_c with C_c^T Bbar_c = 0
    assert v["kyp-rel-deg-2"] == "fails"  # p0 = b1 = 1: on the SPR boundary
    assert v["kyp-rel-deg-2-nonstrict"] == "holds"
    assert v["spr"] == "fails"
    assert v["lyapunov-decrease"] == "holds"
    assert v["lyapunov-derivative-as-printed"] == "fails"
    assert v["smc-gain"] == "fails"  # Gaussian noise is unbounded
    assert by_id(result)["spr"]["evidence"]["pr"] is True


def test_text_table(result: Result) -> None:
    text = format_text(result)
    for c in result.data["claims"]:
        assert c["id"] in text
    assert "hold" in text.splitlines()[-1]


def test_figure_from_saved_result(result: Result, tmp_path: Path) -> None:
    result.save(tmp_path / "prove")
    files = spr_region_figure(Result.load(tmp_path / "prove"), tmp_path / "fig")
    assert [f.suffix for f in files] == [".png", ".svg"]
    assert all(f.stat().st_size > 1000 for f in files)


def _bad_study(tmp_path: Path, old: str, new: str) -> str:
    text = DEFAULT_STUDY.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    return str(path)


@pytest.mark.parametrize(
    "old,new,message",
    [
        ("lambda_den = [1.0, 2.0]", "lambda_den = [1.0, -2.0]", "lambda_den"),
        ("reference_num = [1.0]", "reference_num = [1.0, 1.0]", "relative degree"),
        ("theta0 = [-4.0, 2.0, -5.0, -2.0]", "theta0 = [-4.0, 2.0]", "theta0"),
    ],
)
def test_cli_bad_input_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, message: str
) -> None:
    code = main(["prove", _bad_study(tmp_path, old, new), "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and message in err


def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["prove", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {c["id"] for c in doc["claims"]} >= set(REQUIRED)
    assert doc["provenance"]["study"] == "paper"


def test_strictly_spr_design_passes_every_kyp_claim() -> None:
    """p0 = 0.5 < b1 = 1: the strict condition holds, in both domains, and V uses Q > 0."""
    from workbench.study.model import with_overrides
    from workbench.verify.claims import prove

    study = with_overrides(load_study(), {"mrac.p0": 0.5})
    only = tuple(
        f"workbench.proofs.{m}" for m in ("kyp_rel_deg_2", "spr", "lyapunov_decrease", "spr_region")
    )
    v = {c.id: c.to_dict() for c in prove(study, only=only)}
    assert v["kyp-rel-deg-2"]["verdict"] == "holds"
    assert v["kyp-rel-deg-2"]["margin"] > 1e-6
    assert v["spr"]["verdict"] == "holds"
    assert v["spr"]["margin"] == pytest.approx(0.5, rel=1e-12)  # lim w^2 Re G = b1 - p0
    assert v["lyapunov-decrease"]["verdict"] == "holds"
    assert v["lyapunov-decrease"]["evidence"]["P_from"] == "strict (Q > 0)"
    assert v["spr-design-margin"]["margin"] == pytest.approx(0.5, rel=1e-12)


def test_every_proofs_module_is_registered() -> None:
    import pkgutil

    from workbench import proofs
    from workbench.verify.claims import CLAIMS

    modules = {f"workbench.proofs.{m.name}" for m in pkgutil.iter_modules(proofs.__path__)}
    assert modules == set(CLAIMS)


def test_prove_entries_are_claim_records_key_for_key(result: Result) -> None:
    from workbench.verify.claim import Claim

    entries = result.data["claims"]
    assert [c["id"] for c in entries][:3] == ["matching", "matching-as-printed", "a-c-hurwitz"]
    for entry in entries:
        claim = Claim.from_dict(entry)
        assert claim.to_dict() == entry and list(claim.to_dict()) == list(entry)
        assert list(entry)[:7] == [
            "id",
            "equation",
            "statement",
            "verdict",
            "margin",
            "method",
            "evidence",
        ]
        assert claim.wall_s is not None and claim.wall_s >= 0
    counts = result.data["summary"]
    assert sum(counts.values()) == len(entries)
    spr = Claim.from_dict(next(c for c in entries if c["id"] == "spr"))
    assert spr.verdict == "fails" and not spr.holds
    html = spr._repr_html_()
    assert "<th>verdict</th><td>fails</td>" in html and "24-26" in html
