"""The constraint on psi of the windowed certificate: the inequality it rests on (checked on
random points against psi computed from its definition), its exact validity checks, the exact
check of a constrained storage LMI, the map's refusal of claims outside the assumed excursion,
a re-check that refuses a tampered constraint, and a certificate only the constraint reaches
attacked by the search. (Its place in CLARABEL's conic data is
checked in test_storage_data.py.)"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive import dissipation as ds
from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
from workbench.worstcase.certify.adaptive.windowed.argument import windowed_map
from workbench.worstcase.certify.adaptive.windowed.claim import claim_at, constrained
from workbench.worstcase.certify.adaptive.windowed.constraint import (
    PSI,
    PsiConstraint,
    forms,
    propose,
    split_holds,
)
from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
from workbench.worstcase.certify.certificate import CHECK_FAILED, Failed
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp

HORIZON = 2.5
WINDOWS = 4


@pytest.fixture(scope="module")
def claim() -> tuple[Any, Any, Any]:
    """mrac on the paper study over 2.5 s at dbar 3: a plain claim on 4 windows and the claim
    constrained by it."""
    study = with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})
    problem = build_problem(study, controller="mrac", objective="peak", dbar=3.0, jit=False)
    plain = claim_at(problem, 0.0, WINDOWS)
    assert not isinstance(plain, Failed), plain.reason
    tight = constrained(problem, plain)
    assert not isinstance(tight, Failed), tight.reason
    return problem, plain, tight


def test_the_constraint_bounds_psi(claim: tuple[Any, Any, Any]) -> None:
    """psi = sum theta~_i phi_i, computed from its definition at random states and inputs for
    random theta~ inside the assumed excursion, satisfies [zeta; u]^T G_k [zeta; u] >= 0."""
    _, _, (w, *_rest) = claim
    m, cons = w.model, w.constraint
    G = forms(m, cons, exact=False)
    rows = [np.concatenate(m.outputs_f[nm]) for nm in m.phi_names()]
    n = m.n
    rng = np.random.default_rng(3)
    worst = np.inf
    for k in range(WINDOWS):
        for _ in range(200):
            z = rng.normal(size=n + m.m)
            theta = cons.assumed[k] * rng.uniform(-1, 1, size=len(rows))
            # phi_i = r_i . z depends on psi (z[n + PSI]) through D; solve psi = sum theta_i phi_i
            base = z.copy()
            base[n + PSI] = 0.0
            slope = sum(t * r[n + PSI] for t, r in zip(theta, rows, strict=True))
            psi = sum(t * (r @ base) for t, r in zip(theta, rows, strict=True)) / (1 - slope)
            z[n + PSI] = psi
            worst = min(worst, float(z @ G[k] @ z) / (1.0 + psi**2))
    assert worst >= -1e-12


def test_a_split_is_valid_only_when_exactly_within_the_simplex() -> None:
    good = PsiConstraint(np.full((2, 2), 0.5), np.full((2, 2), 0.5))
    assert split_holds(good, 2, 2) is None
    # 0.5 + 0.5000000000000001 > 1 exactly (and in floats)
    over = PsiConstraint(good.assumed, np.array([[0.5, 0.5], [0.5, 0.5000000000000001]]))
    assert "sums above 1" in (split_holds(over, 2, 2) or "")
    zero = PsiConstraint(good.assumed, np.array([[1.0, 0.0], [0.5, 0.5]]))
    assert "not positive" in (split_holds(zero, 2, 2) or "")
    negative = PsiConstraint(-good.assumed, good.split)
    assert "non-negative" in (split_holds(negative, 2, 2) or "")
    assert "shape" in (split_holds(good, 3, 2) or "")


def test_a_constrained_storage_passes_the_exact_check_only_with_its_forms(
    claim: tuple[Any, Any, Any],
) -> None:
    problem, _, (w, *_rest) = claim
    m = w.model
    exact = forms(m, w.constraint, exact=True)
    # the storage that leans on the constraint most
    (nm, sign), rates = max(w.rates.items(), key=lambda kv: float(np.max(kv[1].mu)))
    assert rates.mu is not None and np.all(rates.mu >= 0) and np.max(rates.mu) > 0
    PL, T = claim[2][3], float(problem.horizon)
    args = (m, nm, sign, rates.P, rates.lam, rates.nu, PL, T)
    assert ds.check_rate(*args, rates.mu, exact)
    assert not ds.check_rate(*args, rates.mu, None)  # multipliers without their forms
    # a constraint that assumes far more excursion (larger kappa) does not hold the storage
    wide = PsiConstraint(w.constraint.assumed * 1e3, w.constraint.split)
    assert not ds.check_rate(*args, rates.mu, forms(m, wide, exact=True))


def test_the_map_gives_no_bound_outside_the_assumed_excursion(
    claim: tuple[Any, Any, Any],
) -> None:
    problem, _, (w, claimed, *_rest) = claim
    image, info = windowed_map(w, claimed, problem.dbar, ball=False)
    assert np.all(np.isfinite(image)) and np.all(np.asarray(image) < np.asarray(claimed))
    outside = [list(row) for row in claimed]
    outside[-1][0] = float(w.constraint.assumed[-1][0]) * 1.01
    image, info = windowed_map(w, outside, problem.dbar, ball=False)
    assert np.all(np.isinf(image)) and np.all(np.isinf(info["Y"]))


def test_the_proposed_constraint_contains_its_seed(claim: tuple[Any, Any, Any]) -> None:
    problem, (w, claimed, *_rest), _ = claim
    cons = propose(w, claimed, problem.dbar)
    na = len(w.model.active)
    assert np.all(cons.assumed >= np.maximum.accumulate(np.asarray(claimed)[:, :na], axis=0))
    assert split_holds(cons, WINDOWS, na) is None


def test_the_recheck_refuses_a_tampered_constraint(claim: tuple[Any, Any, Any]) -> None:
    problem, _, tight = claim
    w, claimed, info, PL, alpha = tight
    cert = windowed_search._candidate(problem, w, claimed, info, PL, alpha, [], 0.0)
    assert cert.details["psi_constrained"] is True
    check = recheck_windowed(problem, cert)
    assert check.ok, check.reason
    # the proven bound is at least the float claim's peak (up to the float chunks' error)
    assert check.bound >= max(info["Y"]) * (1 - 1e-6)
    arrays = dict(cert.arrays)
    arrays["psi_split"] = arrays["psi_split"] * 2  # rows summing to about 2
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and "sums above 1" in (got.reason or "")
    arrays = dict(cert.arrays)
    arrays["psi_assumed"] = arrays["psi_assumed"] * 0.9  # less room than the claim takes
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and got.status == CHECK_FAILED and "post-fixed" in (got.reason or "")
    arrays = {k: v for k, v in cert.arrays.items() if k != "psi_split"}
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and "incomplete" in (got.reason or "")
    arrays = {k: v for k, v in cert.arrays.items() if not k.startswith("mu_phi_1")}
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and "exact check" in (got.reason or "")


def test_a_dbar_only_the_constraint_reaches_is_certified_above_every_attack(
    attack_signals: Any,
) -> None:
    """mrac over 2.5 s at dbar 30: the continuation in dbar needs the constrained storages to get
    there (measured: without them the walk on 4 windows stopped at 23.4 and the bound was null;
    at dbar 20 it closes without them), the certificate re-checks, and no signal of the search
    or of the random and perturbed attacks exceeds it."""
    study = with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})
    problem = build_problem(study, controller="mrac", objective="peak", dbar=30.0, jit=False)
    cert = windowed_search.windowed_bound(problem, windows=(WINDOWS,), descend=True)
    assert cert.certified and cert.bound is not None, cert.reason
    assert cert.details["psi_constrained"] is True
    assert cert.details["continuation"]["dbars"][-1] == 30.0
    again = recheck_windowed(problem, cert)
    assert again.ok and again.bound == pytest.approx(cert.bound, rel=1e-12)
    found = solve_ocp(problem, budget=12, starts=1, seed=30)
    signals = attack_signals(problem, found.best_d, seed=30)
    worst = max(found.best_value, *(problem.value(problem.simulate(d)) for d in signals))
    assert worst <= cert.bound
    assert worst >= 0.5 * cert.bound  # and it is not vacuous
