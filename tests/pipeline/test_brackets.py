"""The region's found worst: scaled on the linear loops (checked against a fresh search),
searched on the others, and the divergence edge where the search's peak grows without bound."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from workbench.pipeline import brackets
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.driver import run_method


@pytest.fixture(scope="module")
def study() -> Any:
    return with_overrides(load_study(), {"worstcase.horizon": 2.0, "worstcase.grid": 0.01})


def test_linear_loop_scales_the_found_worst(study: Any) -> None:
    problem = build_problem(study, controller="fixed", objective="peak", jit=False)
    found = run_method(problem, "ocp", budget=4, starts=1, quiet=True).best_value
    values, diverged = brackets.found_region(problem, found)
    assert diverged is None
    assert values == pytest.approx([found * d / problem.dbar for d in brackets.REGION_DBARS])
    # second method: a fresh search at dbar 2 reaches the scaled value (linear, from rest)
    again = run_method(problem.with_dbar(2.0), "ocp", budget=4, starts=1, quiet=True)
    assert again.best_value == pytest.approx(values[brackets.REGION_DBARS.index(2.0)], rel=1e-3)


def test_adaptive_loop_is_searched_and_divergence_stops_the_grid(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    found = run_method(problem, "ocp", budget=4, starts=1, quiet=True).best_value
    values, diverged = brackets.found_region(problem, found, budget=2)
    assert diverged is None and all(v is not None and v > 0 for v in values)
    assert values[brackets.REGION_DBARS.index(problem.dbar)] == found
    assert all(a < b for a, b in zip(values[:-1], values[1:], strict=True))  # grows with dbar
    real = brackets.run_method

    def blows_up(p: Any, *args: Any, **kwargs: Any) -> Any:  # a loop that diverges from dbar 3
        got = real(p, *args, **kwargs)
        return replace(got, best_value=np.inf) if p.dbar >= 3.0 else got

    monkeypatch.setattr(brackets, "run_method", blows_up)
    values, diverged = brackets.found_region(problem, found, budget=2)
    assert diverged == 3.0
    cut = brackets.REGION_DBARS.index(3.0)
    assert all(v is None for v in values[cut:]) and all(v is not None for v in values[:cut])
