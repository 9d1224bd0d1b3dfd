"""The WorstCase record reads the ``worstcase`` document and gives it back unchanged."""

from __future__ import annotations

import json
from typing import Any

import pytest

from workbench.worstcase.record import WorstCase
from workbench.worstcase.search import driver as search


@pytest.fixture(scope="module")
def fixed_result(small_study: Any) -> Any:
    return search.search_worst_case(study=small_study, controller="fixed", budget=4)


def test_round_trip_is_the_json_document_key_for_key(fixed_result: Any) -> None:
    data = fixed_result.data
    wc = WorstCase.from_dict(data)
    again = wc.to_dict()
    assert again == data
    assert list(again) == list(data)  # same order, so the CLI prints the same text
    assert json.dumps(again, sort_keys=False) == json.dumps(data, sort_keys=False)
    with_provenance = fixed_result.document()
    assert WorstCase.from_dict(with_provenance).to_dict() == data


def test_fixed_loop_bracket_and_table(fixed_result: Any) -> None:
    wc = WorstCase.from_dict(fixed_result.data)
    found, bound = wc.bracket
    assert found is not None and bound is not None
    assert 0.99 * bound <= found <= bound * (1 + 1e-9)  # the analytic l1 bound of a linear loop
    assert wc.fraction_of_bound == pytest.approx(found / bound, rel=1e-12)
    assert wc.resimulation_rel_diff == fixed_result.data["resimulation"]["rel_diff"]
    html = wc._repr_html_()
    assert html.startswith("<table>") and f"{bound:.6g}" in html and "fixed" in html


def test_a_document_without_a_contract_key_is_refused(fixed_result: Any) -> None:
    broken = {k: v for k, v in fixed_result.data.items() if k != "bound"}
    with pytest.raises(ValueError, match="bound"):
        WorstCase.from_dict(broken)
