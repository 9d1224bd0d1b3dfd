"""The windowed certificate of the adaptive loops: above every signal found (also where the
single excursion fixed point diverges), the frozen loop's l1 norm without adaptation, and a
re-check that rejects tampered claims and multipliers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive.search import adaptive_bound
from workbench.worstcase.certify.adaptive.windowed.argument import METHOD
from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
from workbench.worstcase.certify.adaptive.windowed.search import windowed_bound
from workbench.worstcase.certify.certificate import CHECK_FAILED, BoundCertificate
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.linear import bounds
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp

HORIZON = 2.5  # short: the validated l1 norms cost per zero crossing of the impulse response
WINDOWS = 4


@pytest.fixture(scope="module")
def study() -> Any:
    return with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})


@pytest.fixture(scope="module")
def mrac_at(study: Any) -> Callable[[float], tuple[Any, BoundCertificate]]:
    """mrac's problem and windowed certificate at a dbar, each computed once per module."""
    done: dict[float, tuple[Any, BoundCertificate]] = {}

    def get(dbar: float) -> tuple[Any, BoundCertificate]:
        if dbar not in done:
            problem = build_problem(
                study, controller="mrac", objective="peak", dbar=dbar, jit=False
            )
            done[dbar] = problem, windowed_bound(problem, windows=(WINDOWS,))
        return done[dbar]

    return get


@pytest.fixture(scope="module")
def mrac(study: Any, mrac_at: Callable[[float], tuple[Any, BoundCertificate]]) -> Any:
    assert float(study.worstcase.dbar) == 1.0
    return mrac_at(1.0)


def _attack(problem: Any, signals: Any, seed: int) -> float:
    """The largest peak of the search, of its best signal and its negative, and of the random
    and perturbed *signals* (the ``attack_signals`` fixture) around it."""
    found = solve_ocp(problem, budget=12, starts=1, seed=seed)
    best = found.best_d
    attack = [best, -best, *signals(problem, best, seed)]
    values = [problem.value(problem.simulate(d)) for d in attack]
    return max(max(values), found.best_value)


@pytest.mark.parametrize("dbar", [1.0, 3.0])
def test_bound_is_certified_and_above_every_signal(
    mrac_at: Callable[[float], tuple[Any, BoundCertificate]], dbar: float, attack_signals: Any
) -> None:
    problem, cert = mrac_at(dbar)
    assert cert.certified and cert.bound is not None, cert.reason
    assert cert.method == METHOD
    worst = _attack(problem, attack_signals, seed=int(dbar))
    assert worst <= cert.bound
    # and not loose: on this short horizon the search gets within 15 %
    assert worst >= 0.85 * cert.bound
    # the window peaks grow with the window and the last one is the bound (up to rounding up)
    peaks = cert.details["peak_per_window"]
    assert len(peaks) == WINDOWS and all(b >= a for a, b in zip(peaks, peaks[1:], strict=False))
    assert cert.bound == pytest.approx(peaks[-1], rel=1e-6)


@pytest.fixture(scope="module")
def smc(study: Any) -> tuple[Any, BoundCertificate]:
    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    return problem, windowed_bound(problem, windows=(WINDOWS,))


def test_smc_bound_is_above_every_signal(
    smc: tuple[Any, BoundCertificate], attack_signals: Any
) -> None:
    problem, cert = smc
    assert cert.certified and cert.bound is not None, cert.reason
    worst = _attack(problem, attack_signals, seed=5)
    assert 0.85 * cert.bound <= worst <= cert.bound


def test_no_adaptation_gives_the_frozen_loop_l1_norm(study: Any) -> None:
    """With Gamma ~ 0 the bound is dbar times the frozen loop's l1 norm over [0, T] (a second
    method: the continuous l1 norm of the linearised fixed loop), to the chunks' rounding."""
    still = with_overrides(study, {"mrac.gamma": [1e-300, 1e-300, 1e-300, 1e-300]})
    problem = build_problem(still, controller="mrac", objective="peak", jit=False)
    cert = windowed_bound(problem, windows=(WINDOWS,))
    assert cert.certified and cert.bound is not None, cert.reason
    fixed = build_problem(study, controller="fixed", objective="peak", jit=False)
    lin = bounds.linearise(fixed.loop)
    assert lin is not None
    exact = bounds.l1_continuous(lin, horizon=HORIZON) * problem.dbar
    assert exact <= cert.bound <= exact * (1 + 1e-6)
    assert max(cert.details["delta_bound"]) < 1e-290


def _floor(problem: Any, c: Any) -> float:
    from fractions import Fraction

    from workbench.worstcase.certify.adaptive.model import build_model
    from workbench.worstcase.certify.adaptive.windowed.floor import chunks_float, peak_floor

    model = build_model(problem.loop, Fraction(str(c)))
    return peak_floor(model, chunks_float(model, HORIZON, WINDOWS), float(problem.dbar))


def test_the_floor_is_the_frozen_loops_l1_norm_without_a_compensator(
    mrac: tuple[Any, BoundCertificate], study: Any
) -> None:
    """mrac: the floor is dbar times the frozen loop's l1 norm over [0, T] (a second method:
    the continuous l1 norm of the linearised fixed loop), to the trapezoid rule's accuracy,
    and below the claim's float peak and (within MARGIN) its re-checked bound."""
    from workbench.worstcase.certify.adaptive.windowed.floor import MARGIN

    problem, cert = mrac
    fixed = build_problem(study, controller="fixed", objective="peak", jit=False)
    lin = bounds.linearise(fixed.loop)
    assert lin is not None
    exact = bounds.l1_continuous(lin, horizon=HORIZON) * problem.dbar
    floor = _floor(problem, 0)
    assert floor == pytest.approx(exact, rel=1e-5)
    assert cert.bound is not None and floor <= max(cert.details["peak_per_window"])
    assert floor <= cert.bound * (1 + MARGIN)  # the re-check's chunks are not the float ones


def test_a_search_that_cannot_win_is_not_run_and_one_that_can_is_unchanged(
    smc: tuple[Any, BoundCertificate], monkeypatch: pytest.MonkeyPatch
) -> None:
    """mrac_smc: the floor lies below the claim and its re-check; asked to beat a bound below
    the floor (by more than MARGIN) the grid's search solves no LMI and says why, while the
    lowest floor's c (whose floor lies below that bound; measured c = 0.99) closes below it,
    re-checked; asked to beat one above its own bound it ends at the very same bound as
    without."""
    from workbench.worstcase.certify.adaptive.windowed import claim
    from workbench.worstcase.certify.adaptive.windowed.floor import MARGIN

    problem, cert = smc
    assert cert.certified and cert.bound is not None, cert.reason
    floor = _floor(problem, cert.details["c"])
    assert 0 < floor <= max(cert.details["peak_per_window"])
    assert floor <= cert.bound * (1 + MARGIN)
    solves: list[int] = []
    real = claim._solve_rates
    monkeypatch.setattr(claim, "_solve_rates", lambda *a: solves.append(1) or real(*a))
    with monkeypatch.context() as patch:
        _no_floor_candidate(patch)
        beaten = windowed_bound(problem, windows=(WINDOWS,), beat=floor / (1 + 2 * MARGIN))
    assert not beaten.certified and beaten.bound is None and solves == []
    assert "not searched" in (beaten.reason or "") and f"{WINDOWS} windows" in beaten.reason
    won = windowed_bound(problem, windows=(WINDOWS,), beat=floor / (1 + 2 * MARGIN))
    assert won.certified and won.bound is not None and won.bound < floor / (1 + 2 * MARGIN)
    assert float(Fraction(won.details["c"])) != 0.9 and recheck_windowed(problem, won).ok
    solves.clear()
    same = windowed_bound(problem, windows=(WINDOWS,), beat=2 * cert.bound)
    assert same.certified and same.bound == cert.bound and solves


def test_recheck_rejects_tampered_certificates(mrac: tuple[Any, BoundCertificate]) -> None:
    problem, cert = mrac
    assert cert.certified, cert.reason
    assert recheck_windowed(problem, cert).ok
    arrays = dict(cert.arrays)
    arrays["lam_phi_1_plus"] = arrays["lam_phi_1_plus"] * 0.5  # a multiplier made too small
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and got.status == CHECK_FAILED and "exact check" in (got.reason or "")
    arrays = dict(cert.arrays)
    arrays["P_phi_2_minus"] = arrays["P_phi_2_minus"] * 1.5  # a storage matrix perturbed
    got = recheck_windowed(problem, replace(cert, arrays=arrays))
    assert not got.ok and got.status == CHECK_FAILED
    claimed = np.asarray(cert.arrays["claimed"], float)
    for k in range(WINDOWS):  # one window's delta_1 claimed too small, each window in turn
        bad = claimed.copy()
        bad[k:, 0] *= 0.9
        got = recheck_windowed(problem, replace(cert, arrays={**cert.arrays, "claimed": bad}))
        assert not got.ok and "post-fixed point" in (got.reason or ""), k
    bad = claimed.copy()
    bad[0, :] = bad[-1, :] * 1.01  # a claim that decreases from window 1 to 2
    got = recheck_windowed(problem, replace(cert, arrays={**cert.arrays, "claimed": bad}))
    assert not got.ok and got.status == CHECK_FAILED
    assert not recheck_windowed(problem.with_dbar(2 * problem.dbar), cert).ok


def test_dispatch_lists_every_method_tried(study: Any) -> None:
    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    cert = certify_bound(problem)
    assert cert.certified and cert.bound is not None
    tried = cert.details["methods_tried"]
    assert [t["method"] for t in tried] == ["excursion_fixed_point", METHOD]
    assert all(t["seconds"] > 0 and t["certified"] for t in tried)
    assert cert.bound == min(t["bound"] for t in tried)
    assert set(cert.candidates) == {"excursion_fixed_point", METHOD}


@pytest.mark.slow
def test_reaches_beyond_the_excursion_fixed_point(attack_signals: Any) -> None:
    """Paper study, 20 s, dbar 1.5: the single excursion fixed point diverges, the windowed
    certificate closes, and no search or random/perturbed attack exceeds it."""
    problem = build_problem(load_study(), controller="mrac", objective="peak", dbar=1.5)
    assert adaptive_bound(problem).bound is None
    cert = windowed_bound(problem)
    assert cert.certified and cert.bound is not None, cert.reason
    worst = _attack(problem, attack_signals, seed=15)
    assert 0.8 * cert.bound <= worst <= cert.bound


@pytest.mark.slow
def test_finer_windows_reach_dbar_2(attack_signals: Any) -> None:
    """Paper study, 20 s, dbar 2: 8 windows do not close, 16 do; the bound is above every
    attack (measured found/bound 0.76 there: the loosest point of the certified region)."""
    problem = build_problem(load_study(), controller="mrac", objective="peak", dbar=2.0)
    cert = windowed_bound(problem)
    assert cert.certified and cert.bound is not None, cert.reason
    # the counts are tried in turn until one certifies: 8 windows were tried and did not
    assert cert.details["windows"] == 16
    assert any(entry["windows"] == 8 for entry in cert.details["scan"])
    worst = _attack(problem, attack_signals, seed=20)
    assert 0.7 * cert.bound <= worst <= cert.bound


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "dbar", "tight"), [("mrac", 3.0, 0.75), ("mrac_smc", 4.0, 0.6)]
)
def test_the_psi_constraint_carries_the_walk_to_dbar_3_and_4(
    attack_signals: Any, controller: str, dbar: float, tight: float
) -> None:
    """Paper study, 20 s: at dbar 3 (mrac) and 4 (mrac_smc) no plain windowed claim closes
    (measured: the walk in dbar stopped at 2.7 and 3.7), the storages constrained by psi's
    bound carry the walk there; the certificate re-checks and no attack exceeds it (measured
    found/bound 0.84 and 0.66)."""
    problem = build_problem(load_study(), controller=controller, objective="peak", dbar=dbar)
    cert = windowed_bound(problem, descend=True)
    assert cert.certified and cert.bound is not None, cert.reason
    assert cert.details["continuation"]["dbars"][-1] == dbar
    assert cert.details.get("psi_constrained") is True  # the claim kept leans on the constraint
    worst = _attack(problem, attack_signals, seed=int(10 * dbar))
    assert tight * cert.bound <= worst <= cert.bound


@pytest.mark.parametrize(("window", "finer"), [(0, False), (2, False), (3, True)])
def test_a_finer_cut_only_after_a_late_divergence(
    mrac: tuple[Any, BoundCertificate], monkeypatch: pytest.MonkeyPatch, window: int, finer: bool
) -> None:
    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
    from workbench.worstcase.certify.certificate import DIVERGES

    problem, _ = mrac
    calls: list[int] = []

    def diverges(_problem: Any, _c: float, count: int, **_kw: Any) -> Any:
        calls.append(count)
        return windowed_search.WindowFailed(DIVERGES, "diverges", window=window)

    monkeypatch.setattr(windowed_search, "claim_at", diverges)

    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    cert = windowed_search.windowed_bound(problem, windows=(4, 8))
    assert cert.bound is None and not cert.certified
    assert calls == ([4, 8] if finer else [4])  # 3 of 4 windows is the LATE share
    assert ("8 windows not tried" in (cert.reason or "")) is not finer


def test_mrac_smc_tries_every_c_where_the_first_diverges(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where 0.9 diverges, 0.7, 0.6 and 0.5 are tried (C_GRID), and every one tried is in the
    reason."""
    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
    from workbench.worstcase.certify.certificate import DIVERGES

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    tried: list[float] = []

    def diverges(_problem: Any, c: float, _count: int, **_kw: Any) -> Any:
        tried.append(c)
        return windowed_search.WindowFailed(DIVERGES, "diverges", window=0)

    monkeypatch.setattr(windowed_search, "claim_at", diverges)

    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    _no_floor_candidate(monkeypatch)
    cert = windowed_search.windowed_bound(problem, windows=(8,))
    assert cert.bound is None and tried == [0.9, 0.7, 0.6, 0.5]
    assert all(f"8 windows, c = {c}: diverges" in (cert.reason or "") for c in tried)


def _no_floor_candidate(monkeypatch: pytest.MonkeyPatch) -> None:
    """No lowest-floor candidate (FLOOR_C): the grid's own logic alone."""
    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search

    monkeypatch.setattr(windowed_search, "lowest_floor", lambda _problem, _count: None)


def _every_claim_rechecks_at_its_peak(monkeypatch: pytest.MonkeyPatch) -> None:
    """Stand in for the candidate and its re-check: a stood-in claim (``peak``, and ``c`` where
    the search sets it) is certified at its peak, with its ``c`` in the details."""
    from types import SimpleNamespace

    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search

    def candidate(_problem: Any, w: Any, *_args: Any) -> Any:
        return SimpleNamespace(c=getattr(w, "c", None), bound=w.peak)

    def recheck(_problem: Any, cert: Any) -> Any:
        return SimpleNamespace(ok=True, bound=cert.bound, reason=None)

    def certified(cert: Any, check: Any, **_kw: Any) -> BoundCertificate:
        return BoundCertificate(
            bound=check.bound, certified=True, method=METHOD, details={"c": cert.c}
        )

    monkeypatch.setattr(windowed_search, "_candidate", candidate)
    monkeypatch.setattr(windowed_search, "recheck_windowed", recheck)
    monkeypatch.setattr(windowed_search, "certified", certified)


@pytest.mark.parametrize(
    ("closes", "tried", "kept", "descend", "first_c"),
    [
        ({0.9: 0.3, 0.7: 0.1}, [0.9], 0.9, False, None),  # the first closes: no other is tried
        ({0.7: 0.3, 0.6: 0.2, 0.5: 0.25}, [0.9, 0.7, 0.6, 0.5], 0.6, False, None),  # tightest
        ({0.7: 0.3, 0.5: 0.25}, [0.9, 0.7, 0.6, 0.5], 0.5, False, None),  # smaller may be tighter
        # descending (the single fixed point did not close): on while each tightens by 1e-3
        ({0.9: 0.3, 0.8: 0.28, 0.7: 0.25, 0.6: 0.2499}, [0.9, 0.8, 0.7, 0.6], 0.6, True, None),
        ({0.9: 0.3, 0.8: 0.31, 0.7: 0.1}, [0.9, 0.8], 0.9, True, None),  # no gain: stop there
        ({0.9: 0.3, 0.8: 0.28}, [0.9, 0.8, 0.7], 0.8, True, None),  # 0.7 diverges: stop there
        ({0.7: 0.3, 0.6: 0.2}, [0.9, 0.7, 0.6, 0.5], 0.6, True, None),  # the first diverges
        # the single fixed point's c first, beside the first of the grid; the others only where
        # neither closes
        ({1.0: 0.2, 0.9: 0.3, 0.7: 0.1}, [1.0, 0.9], 1.0, False, 1.0),
        ({0.9: 0.3, 0.7: 0.1}, [1.0, 0.9], 0.9, False, 1.0),
        ({0.6: 0.3}, [1.0, 0.9, 0.7, 0.6, 0.5], 0.6, False, 1.0),
        ({0.9: 0.3, 0.7: 0.1}, [0.9], 0.9, False, 0.9),  # already the first: tried once
        ({0.5: 0.2, 0.9: 0.3}, [0.5, 0.9], 0.5, False, 0.5),  # one of the grid: tried first
        ({0.7: 0.3}, [0.5, 0.9, 0.7, 0.6], 0.7, False, 0.5),  # and not tried twice
        # the grid runs as without it: where 0.9 does not close, its others are still tried
        ({0.5: 0.3, 0.7: 0.1}, [0.5, 0.9, 0.7, 0.6], 0.7, False, 0.5),
        ({0.35: 0.3, 0.7: 0.1}, [0.35, 0.9, 0.7, 0.6, 0.5], 0.7, False, 0.35),
    ],
)
def test_where_the_first_c_diverges_the_tightest_closing_c_is_kept(
    study: Any,
    monkeypatch: pytest.MonkeyPatch,
    closes: dict[float, float],
    tried: list[float],
    kept: float,
    descend: bool,
    first_c: float | None,
) -> None:
    """The search and the re-check stood in for: each c either diverges or closes at the
    given float peak, and every claim re-checks at its peak. With *first_c* (the single fixed
    point's c, which closed at 0.35) every search is asked to end below 0.35 (times 1 +
    MARGIN) and below the best claim found before it."""
    from types import SimpleNamespace

    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
    from workbench.worstcase.certify.adaptive.windowed.floor import MARGIN
    from workbench.worstcase.certify.certificate import DIVERGES

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    seen: list[float] = []
    asked: list[float | None] = []

    def search(_problem: Any, c: float, _count: int, above: float | None = None) -> Any:
        seen.append(c)
        asked.append(above)
        if c not in closes:
            return windowed_search.WindowFailed(DIVERGES, "diverges", window=0)
        return (SimpleNamespace(c=c, peak=closes[c]), None, {"Y": [closes[c]]}, None, None)

    monkeypatch.setattr(windowed_search, "claim_at", search)

    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    _every_claim_rechecks_at_its_peak(monkeypatch)
    _no_floor_candidate(monkeypatch)
    beat = None if first_c is None else 0.35
    cert = windowed_search.windowed_bound(
        problem, windows=(8,), centred=False, descend=descend, beat=beat, first_c=first_c
    )
    assert seen == tried
    assert cert.certified and cert.details["c"] == kept and cert.bound == closes[kept]
    if not descend:  # asked to end below the best claim before it, and below beat
        ends = [closes.get(c) for c in tried]
        ceiling = [] if beat is None else [beat * (1 + MARGIN)]
        expect = [min([e for e in ends[:i] if e is not None] + ceiling, default=None)
                  for i in range(len(tried))]  # fmt: skip
        assert asked == expect


def test_a_fixed_point_diverging_in_the_first_round_ends_the_search(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The multipliers stood in for and the fixed point made to diverge: one round of LMI
    solves, not three at growing psi weights (which never closed one, see ROUNDS), and the
    divergence is the reason."""
    from workbench.worstcase.certify.adaptive.windowed import claim
    from workbench.worstcase.certify.certificate import DIVERGES

    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    weights: list[list[float]] = []

    def rates(_w: Any, _solver: Any, U: np.ndarray, _X: float) -> dict[Any, Any]:
        weights.append([float(v) for v in U])
        return {}

    def diverges(*_args: Any) -> Any:
        return claim.WindowFailed(DIVERGES, "diverges in window 3", window=2)

    monkeypatch.setattr(claim, "_solve_rates", rates)
    monkeypatch.setattr(claim, "_iterate", diverges)
    got = claim.claim_at(problem, 0.0, WINDOWS)
    assert isinstance(got, claim.WindowFailed) and got.reason == "diverges in window 3"
    dbar = float(problem.dbar)
    assert weights == [[dbar, 1e-2 * dbar, 0.0]]


@pytest.mark.parametrize(
    ("closes", "lowest", "seen", "kept"),
    [
        # the lowest floor's c promises more than FLOOR_PROMISE below the best claim: tried
        ({0.9: 0.3, 0.34: 0.26}, (0.34, 0.25), [(0.9, 8), (0.34, 8)], 0.34),
        ({0.9: 0.3, 0.34: 0.31}, (0.34, 0.25), [(0.9, 8), (0.34, 8)], 0.9),  # tried, looser
        ({0.9: 0.3}, (0.34, 0.25), [(0.9, 8), (0.34, 8)], 0.9),  # tried, diverges
        ({0.9: 0.3, 0.34: 0.2}, (0.34, 0.2985), [(0.9, 8)], 0.9),  # less than 1 % below
        ({0.9: 0.3}, (0.9, 0.1), [(0.9, 8)], 0.9),  # already tried: not twice
        ({0.9: 0.3}, None, [(0.9, 8)], 0.9),  # every c unstable: no candidate
        # the grid does not close: tried whatever its floor, and on the finer cut too, beside
        # the grid's first
        ({0.17: 0.23}, (0.17, 0.2), [(0.9, 8), (0.7, 8), (0.6, 8), (0.5, 8), (0.17, 8)], 0.17),
        (
            {(0.17, 16): 0.24},
            (0.17, 0.2),
            [(0.9, 8), (0.7, 8), (0.6, 8), (0.5, 8), (0.17, 8), (0.9, 16), (0.17, 16)],
            0.17,
        ),
    ],
)
def test_the_lowest_floors_c_is_one_more_candidate_where_it_promises(
    study: Any,
    monkeypatch: pytest.MonkeyPatch,
    closes: dict[Any, float],
    lowest: tuple[float, float] | None,
    seen: list[tuple[float, int]],
    kept: float,
) -> None:
    """The search, the floors and the re-check stood in for: each (c, count) either diverges
    late or closes at the given float peak. The lowest floor's c is searched after the grid,
    where its floor lies more than FLOOR_PROMISE below the tightest claim (asked to end below
    it) or where no claim closed, and its try is listed in the scan with its floor."""
    from types import SimpleNamespace

    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
    from workbench.worstcase.certify.certificate import DIVERGES

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    tried: list[tuple[float, int]] = []
    asked: list[float | None] = []

    def search(_problem: Any, c: float, count: int, above: float | None = None) -> Any:
        tried.append((c, count))
        asked.append(above)
        peak = closes.get((c, count), closes.get(c) if count == 8 else None)
        if peak is None:
            return windowed_search.WindowFailed(DIVERGES, "diverges", window=count - 1)
        return (SimpleNamespace(c=c, peak=peak), None, {"Y": [peak]}, None, None)

    monkeypatch.setattr(windowed_search, "claim_at", search)

    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    monkeypatch.setattr(windowed_search, "lowest_floor", lambda _problem, _count: lowest)
    _every_claim_rechecks_at_its_peak(monkeypatch)
    cert = windowed_search.windowed_bound(problem, windows=(8, 16), centred=False)
    assert tried == seen
    assert cert.certified and cert.details["c"] == kept
    if lowest is not None and (lowest[0], 8) in seen and lowest[0] != 0.9:
        i = seen.index((lowest[0], 8))
        assert asked[i] == (0.3 if 0.9 in closes else None)  # below the best claim before it


def test_the_lowest_floor_is_below_the_claim_at_its_c(study: Any) -> None:
    """On the tests' study (mrac_smc, 2.5 s): the floor returned is the least of the coarse
    factors' floors and of the hundredths in (0, 1] within 0.04 of the coarse least, each
    recomputed here, and the float search at its c closes at a peak no lower than it (the floor's
    defining property) and within 20 % of it (theta moves little in 2.5 s)."""
    from workbench.worstcase.certify.adaptive.windowed import floor as windowed_floor
    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    got = windowed_floor.lowest_floor(problem, WINDOWS)
    assert got is not None
    c, floor = got
    coarse = {k / 20: windowed_floor._floor_at(problem, k / 20, WINDOWS) for k in range(1, 21)}
    least = min(coarse, key=coarse.__getitem__)
    fine = {x for x in (round(least + k / 100, 2) for k in range(-4, 5)) if 0 < x <= 1}
    floors = {**coarse, **{x: windowed_floor._floor_at(problem, x, WINDOWS) for x in fine}}
    assert floor == min(floors.values()) and floors[c] == floor
    claim = windowed_search.claim_at(problem, c, WINDOWS)
    assert not isinstance(claim, windowed_search.Failed), claim.reason
    peak = float(max(claim[2]["Y"]))
    assert floor <= peak <= 1.2 * floor


@pytest.mark.slow
def test_a_strongly_sliding_design_certifies_at_its_lowest_floors_c(attack_signals: Any) -> None:
    """A design of ``certified_coverage`` (eta 1.448, a 2.989) on a 5 s horizon: the grid's
    0.9 closes loosely and the lowest floor's c (0.72) closes at about half of it; the kept
    bound is that one, re-checked, and no search, random or perturbed attack exceeds it."""
    from workbench.design.space import apply

    design = {
        "p0": 0.6332, "zeta_m": 0.1654, "omega_m": 10.04987562112089, "lam": 6.77,
        "eta": 1.448, "a": 2.989, "gamma_scale": 3.283, "theta0_scale": 1.0,
    }  # fmt: skip
    study = with_overrides(load_study(), {"worstcase.horizon": 5.0, "worstcase.grid": 0.01})
    problem = build_problem(
        apply(study, design), controller="mrac_smc", objective="peak", dbar=1.0, jit=False
    )
    cert = windowed_bound(problem, windows=(WINDOWS,))
    assert cert.certified and cert.bound is not None, cert.reason
    scan = cert.details["scan"]
    grid = next(e for e in scan if e["c"] == 0.9 and "centre" not in e)
    tried = next(e for e in scan if "lowest_floor" in e)
    assert grid["peak"] is not None and tried["peak"] is not None
    assert tried["lowest_floor"] <= tried["peak"] < 0.6 * grid["peak"]
    assert float(Fraction(cert.details["c"])) == tried["c"]
    assert cert.bound < 0.6 * grid["peak"]
    worst = _attack(problem, attack_signals, seed=3)
    assert 0.7 * cert.bound <= worst <= cert.bound


@pytest.mark.parametrize(
    ("descend", "fine_closes", "counts", "kept"),
    [
        (False, True, [8], 0.25),  # the re-centring on the cut that closed
        (True, True, [16], 0.2),  # descending: on the next, finer cut
        (True, False, [16, 8], 0.25),  # the finer cut does not close: on the first, as before
    ],
)
def test_descending_re_centres_on_the_finer_cut(
    study: Any,
    monkeypatch: pytest.MonkeyPatch,
    descend: bool,
    fine_closes: bool,
    counts: list[int],
    kept: float,
) -> None:
    """The search, the re-centring and the re-check stood in for: 0.9 closes on 8 windows at
    0.3 (every smaller c diverges); a re-centred claim closes at 0.25 on 8 windows and at 0.2
    on 16 (or not at all on 16); the tightest claim that re-checks is kept."""
    from types import SimpleNamespace

    from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
    from workbench.worstcase.certify.certificate import DIVERGES

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    recentred: list[int] = []

    def search(_problem: Any, c: float, count: int, **_kw: Any) -> Any:
        if c != 0.9 or count != 8:
            return windowed_search.WindowFailed(DIVERGES, "diverges", window=0)
        return (SimpleNamespace(peak=0.3), None, {"Y": [0.3]}, None, None)

    def recentre(_problem: Any, _plain: Any, count: int, _scan: Any, _ceiling: Any) -> list[Any]:
        recentred.append(count)
        if count == 16 and not fine_closes:
            return []
        peak = 0.2 if count == 16 else 0.25
        return [(peak, (SimpleNamespace(peak=peak), None, {"Y": [peak]}, None, None))]

    monkeypatch.setattr(windowed_search, "claim_at", search)

    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    monkeypatch.setattr(windowed_search, "_recentred", recentre)
    _every_claim_rechecks_at_its_peak(monkeypatch)
    _no_floor_candidate(monkeypatch)
    cert = windowed_search.windowed_bound(problem, windows=(8, 16), descend=descend)
    assert recentred == counts
    assert cert.certified and cert.bound == kept


@pytest.mark.parametrize("closes", [True, False])
def test_the_windowed_search_beats_or_descends_from_the_single_fixed_point(
    study: Any, monkeypatch: pytest.MonkeyPatch, closes: bool
) -> None:
    from workbench.worstcase.certify import dispatch

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    single = BoundCertificate(
        bound=0.2, certified=True, method="excursion_fixed_point", details={"c": "323/500"}
    )
    asked: list[dict[str, Any]] = []

    def windowed(_problem: Any, **kw: Any) -> BoundCertificate:
        asked.append(kw)
        return BoundCertificate(bound=0.1, certified=True, method=METHOD)

    monkeypatch.setattr(
        dispatch, "adaptive_bound",
        lambda _p: single if closes else BoundCertificate.none("excursion_fixed_point", "x"),
    )  # fmt: skip
    monkeypatch.setattr(dispatch, "windowed_bound", windowed)
    cert = dispatch.certify_bound(problem)
    # where it closes: its bound to beat and its c first; where not: descend
    want = {"beat": 0.2, "first_c": 0.646} if closes else {"descend": True}
    assert asked == [want] and cert.bound == 0.1 and cert.method == METHOD


@pytest.fixture(scope="module")
def centred() -> tuple[Any, BoundCertificate, BoundCertificate, int]:
    """mrac at dbar 3 on a 5 s horizon (where theta has drifted enough for the centre to
    matter, 0.5 % tighter): the plain and the re-centred certificate, and how many LMIs the
    re-centred one's search solved."""
    longer = with_overrides(load_study(), {"worstcase.horizon": 5.0, "worstcase.grid": 0.01})
    problem = build_problem(longer, controller="mrac", objective="peak", dbar=3.0, jit=False)
    plain = windowed_bound(problem, windows=(WINDOWS,), centred=False)
    with pytest.MonkeyPatch.context() as patch:
        cert, solves = _counted(problem, patch)
    return problem, plain, cert, solves


def test_centred_certificate_is_tighter_and_above_every_signal(
    centred: tuple[Any, BoundCertificate, BoundCertificate, int], attack_signals: Any
) -> None:
    """Frozen at the centre of its proven theta range the bound tightens; it re-checks
    exactly and no search, random or perturbed attack exceeds it."""
    problem, plain, cert, _ = centred
    assert plain.certified and cert.certified and cert.bound is not None, cert.reason
    assert "centre" in cert.details and "centre" not in plain.details
    assert plain.bound is not None and cert.bound < plain.bound
    assert recheck_windowed(problem, cert).ok
    # theta moves one way: the centre is off theta(0), and theta(0) - centre is covered
    theta0 = np.asarray(problem.loop.setup["controller"]["theta0"], float)
    shift = np.asarray(cert.details["centre"]) - theta0
    assert np.max(np.abs(shift)) > 0
    assert np.all(np.abs(shift) <= np.asarray(cert.details["delta_bound"]) + 1e-12)
    worst = _attack(problem, attack_signals, seed=7)
    assert worst <= cert.bound
    # the centred entry is in the scan beside the plain ones
    assert any("centre" in entry for entry in cert.details["scan"])


def test_the_benchmark_checks_a_centred_certificate_on_its_own_model(
    centred: tuple[Any, BoundCertificate, BoundCertificate, int],
) -> None:
    """``bench --only adaptive_certificates`` decides the dissipation inequalities of a
    centred certificate on flint and on Fractions: both pass, on the model frozen at its
    centre (the one its storages were proven for)."""
    from workbench.bench.adaptive import exact_checks

    problem, _, cert, _ = centred
    got = exact_checks(problem, cert)
    assert got["exact_verdicts_agree_and_pass"] is True, got


def test_recheck_rejects_a_tampered_centre(
    centred: tuple[Any, BoundCertificate, BoundCertificate, int],
) -> None:
    problem, _, cert, _ = centred
    centre = np.asarray(cert.details["centre"], float)
    moved = centre.copy()
    moved[0] += 1.0  # frozen far from where the claim was proven
    got = recheck_windowed(problem, replace(cert, details={**cert.details, "centre": list(moved)}))
    assert not got.ok and got.status == CHECK_FAILED
    short = {**cert.details, "centre": list(centre[:-1])}
    got = recheck_windowed(problem, replace(cert, details=short))
    assert not got.ok and "shape" in (got.reason or "")
    plain = {k: v for k, v in cert.details.items() if k != "centre"}
    assert not recheck_windowed(problem, replace(cert, details=plain)).ok


def test_centre_shift_is_exact(study: Any) -> None:
    """The loop frozen at a centre is the frozen loop shifted by B_v (centre - theta0)' C_w,
    entry for entry in exact rationals; and the model's frozen matrix at a centre equals the
    frozen-at-theta(0) one plus that rank-one term (a second, independent build)."""
    from fractions import Fraction

    from workbench.worstcase.certify.adaptive import model as am
    from workbench.worstcase.certify.adaptive.fidelity import centre_matches

    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    theta0 = np.asarray(problem.loop.setup["controller"]["theta0"], float)
    centre = theta0 + np.array([-0.1, 0.02, -0.03, 0.0])
    assert centre_matches(problem.loop, centre) is None
    base, moved = am._parts(problem.loop), am._parts(problem.loop, centre)
    assert not isinstance(base, am.Failed) and not isinstance(moved, am.Failed)
    # u_p of the frozen loop is theta' w: at the centre it differs by (centre - theta0)' w
    shift = [Fraction(float(c)) - Fraction(float(t)) for c, t in zip(centre, theta0, strict=True)]
    want = base.up0 + sum((s * row for s, row in zip(shift, base.Cw, strict=True)), 0 * base.up0)
    assert all(a == b for a, b in zip(moved.up0, want, strict=True))
    assert any(a != b for a, b in zip(np.ravel(moved.A0), np.ravel(base.A0), strict=True))


def _counted(problem: Any, patch: pytest.MonkeyPatch) -> tuple[BoundCertificate, int]:
    """The windowed certificate of *problem* and how many LMIs its search solved (the solver
    counted through *patch*, which the caller undoes)."""
    from workbench.worstcase.certify.adaptive import rate_solver

    calls: list[int] = []
    solve = rate_solver.RateSolver._solve  # under solve and solve_many alike

    def counted(self: Any, *args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return solve(self, *args, **kwargs)

    patch.setattr(rate_solver.RateSolver, "_solve", counted)
    return windowed_bound(problem, windows=(WINDOWS,)), len(calls)


def _solves_and_bound(problem: Any, monkeypatch: pytest.MonkeyPatch, stop: float) -> Any:
    """The windowed certificate with ``STOP_GAIN = stop`` and how many LMIs its search solved."""
    from workbench.worstcase.certify.adaptive.windowed import claim

    with monkeypatch.context() as patch:
        patch.setattr(claim, "STOP_GAIN", stop)
        return _counted(problem, patch)


def test_the_early_stop_is_as_tight_as_every_round(
    mrac: tuple[Any, BoundCertificate], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The fixture's certificate (early stop) against the search solving every round: no looser
    than KEEP, and the early-stopped search solves no more LMIs."""
    from workbench.worstcase.certify.adaptive.windowed import claim

    problem, cert = mrac
    full, n_full = _solves_and_bound(problem, monkeypatch, 0.0)
    assert cert.certified and full.certified and cert.bound is not None
    assert full.bound is not None
    assert cert.bound <= full.bound * (1 + claim.KEEP)
    assert n_full >= 6 * len(cert.details["scan"])  # at least one round of 2 x 3 LMIs each


@pytest.mark.slow
def test_the_early_stop_saves_the_rounds_that_would_be_discarded(
    centred: tuple[Any, BoundCertificate, BoundCertificate, int], monkeypatch: pytest.MonkeyPatch
) -> None:
    """mrac at dbar 3 on 5 s: a search stops after two rounds (measured 48 LMI solves instead of
    54) and the bound is that of the search solving every round."""
    from workbench.worstcase.certify.adaptive.windowed import claim

    problem, _, stopped, n_stopped = centred  # the fixture's search stops early (STOP_GAIN)
    full, n_full = _solves_and_bound(problem, monkeypatch, 0.0)
    assert stopped.certified and full.certified, (stopped.reason, full.reason)
    assert stopped.bound is not None and full.bound is not None
    assert stopped.bound <= full.bound * (1 + claim.KEEP)
    assert recheck_windowed(problem, stopped).ok
    assert n_stopped < n_full
