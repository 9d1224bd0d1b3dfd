"""The float screen of the dissipation LMIs' answers agrees with the exact check: an answer it
passes is proven, an answer made infeasible is refused before any exact arithmetic."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive import dissipation as ds
from workbench.worstcase.certify.adaptive.model import build_model
from workbench.worstcase.problem import build_problem

HORIZON = 2.5


@pytest.fixture(scope="module")
def solver() -> Any:
    study = with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})
    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    model = build_model(problem.loop, Fraction(9, 10))
    PL, _ = ds.lyapunov_weight(model.Af)
    return model, PL, ds.RateSolver(model, PL, horizon=HORIZON, segments=4)


def test_screened_answer_passes_the_exact_check(solver: Any) -> None:
    model, PL, rs = solver
    got = rs.solve("phi_1", 1, np.array([1.0, 0.01, 0.05]), 0.5)
    assert got is not None and rs.violated is None
    M = ds.quadratic_form(model, "phi_1", exact=False)
    assert rs.violation(M, *got) <= ds.VIOLATION
    assert ds.check_rate(model, "phi_1", 1, *got, PL, HORIZON)


def test_an_infeasible_answer_is_refused(solver: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    model, PL, rs = solver
    good = rs.solve("phi_2", -1, np.array([1.0, 0.01, 0.05]), 0.5)
    assert good is not None
    P, lam, nu = good
    bad = (P, lam * 0.5, nu)  # multipliers too small: the inequalities fail
    M = -ds.quadratic_form(model, "phi_2", exact=False)
    assert rs.violation(M, *bad) > ds.VIOLATION
    assert not ds.check_rate(model, "phi_2", -1, *bad, PL, HORIZON)
    monkeypatch.setattr(rs, "_attempt", lambda *_a, **_k: bad)
    assert rs.solve("phi_2", -1, np.array([1.0, 0.01, 0.05]), 0.5) is None
    assert rs.violated is not None and rs.violated > ds.VIOLATION
