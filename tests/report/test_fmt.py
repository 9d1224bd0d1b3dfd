"""Formatting helpers: any value in, a short readable string out."""

from __future__ import annotations

import math

from workbench.report.fmt import brief, equation, get, num, outcome, pct, rel_error


def test_numbers_keep_five_significant_digits_and_name_special_values() -> None:
    assert num(9.566312) == "9.5663" and num(0.0012636) == "0.0012636"
    assert num(7.03e10) == "7.0300e+10" and num(1e-10) == "1.0000e-10"
    assert num(None) == "\u2014" and num(math.nan) == "NaN" and num(math.inf) == "\u221e"
    assert num(True) == "yes" and num(6) == "6" and num([18.0, 10.0]) == "[18, 10]"


def test_relative_errors_and_percentages() -> None:
    assert rel_error(7.605, 9.5663) == (7.605 - 9.5663) / 9.5663
    assert rel_error(1.0, 0.0) is None and rel_error("x", 1.0) is None
    assert pct(-0.205) == "-20.5 %" and pct(0.00457) == "+0.457 %" and pct(None) == "\u2014"


def test_verdicts_map_to_the_reports_outcomes() -> None:
    assert outcome("holds") == "reproduced" and outcome("fails") == "contradicted"
    assert outcome("inconclusive") == "inconclusive" and outcome(None) == "not available"
    assert outcome(True) == "reproduced" and outcome(False) == "contradicted"


def test_equation_labels() -> None:
    assert equation("27") == "eq 27" and equation("14-21") == "eqs 14-21"
    assert equation("12, 35") == "eqs 12, 35" and equation("Table III") == "Table III"


def test_brief_puts_explanations_first_and_summarises_matrices() -> None:
    text = brief({"P": [[1.0, 0.0], [0.0, 1.0]], "margin": 0.5, "reason": "exact test"})
    assert text.startswith("reason: exact test") and "2\u00d72 matrix" in text
    assert len(brief({"note": "word " * 500})) <= 702


def test_get_follows_dotted_paths() -> None:
    data = {"a": {"b": [1, 2, {"c": 3}]}}
    assert get(data, "a.b.2.c") == 3 and get(data, "a.x", "none") == "none"


def test_study_paths_are_shown_without_the_machines_folders(tmp_path, monkeypatch) -> None:
    from workbench.report.fmt import study_path
    from workbench.study.model import DEFAULT_STUDY

    assert study_path(DEFAULT_STUDY) == "workbench/studies/paper.toml"
    (tmp_path / "sub").mkdir()
    inside = tmp_path / "sub" / "mine.toml"
    monkeypatch.chdir(tmp_path)
    assert study_path(inside) == "sub/mine.toml"
    assert study_path("/elsewhere/tmp/xyz/beam.toml") == "beam.toml"
    assert study_path(None) == study_path("") == "not found"
