"""Certified bounds of the adaptive loops: above every signal found, exact when Gamma = 0,
null with a reason where the argument does not close, and a re-check that rejects tampering."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from typing import Any

import numpy as np
import pytest

from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive.fidelity import model_matches
from workbench.worstcase.certify.adaptive.model import build_model
from workbench.worstcase.certify.adaptive.search import adaptive_bound, recheck_adaptive
from workbench.worstcase.certify.adaptive.storage_data import StorageShape
from workbench.worstcase.certify.certificate import CHECK_FAILED, BoundCertificate, Failed
from workbench.worstcase.linear import bounds
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp

HORIZON = 2.5  # short: the validated l1 norms cost per zero crossing of the impulse response


@pytest.fixture(scope="module")
def study() -> Any:
    return with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})


@pytest.fixture(scope="module")
def mrac(study: Any) -> tuple[Any, BoundCertificate]:
    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    return problem, adaptive_bound(problem)


def _drift_values(problem: Any, signals: list[np.ndarray]) -> np.ndarray:
    """max_t |theta_i(t) - theta_i(0)| per entry, over the given signals."""
    sl = problem.loop.theta_slice()
    theta0 = problem.loop.x0[sl]
    worst = np.zeros(theta0.size)
    for d in signals:
        x = problem.states(d)
        worst = np.maximum(worst, np.max(np.abs(x[sl] - theta0[:, None]), axis=1))
    return worst


def test_bound_is_certified_and_above_every_signal(
    mrac: tuple[Any, BoundCertificate], attack_signals: Any
) -> None:
    problem, cert = mrac
    assert cert.certified and cert.bound is not None, cert.reason
    found = solve_ocp(problem, budget=12, starts=1, seed=0)
    signals = [found.best_d, *attack_signals(problem, found.best_d)]
    values = [problem.value(problem.simulate(d)) for d in signals]
    assert max(values) <= cert.bound
    # and not loose: the search gets within 15 % on this short horizon
    assert max(values) >= 0.85 * cert.bound
    # the excursion bounds hold on every one of those signals
    drift = _drift_values(problem, signals)
    delta = np.asarray(cert.details["delta_bound"])
    assert np.all(drift <= delta)
    assert np.all(drift[:3] > 0) and delta[3] == 0.0  # theta_4 multiplies r = 0: never moves


def test_drift_bound_is_above_the_drift_found(study: Any, mrac: Any) -> None:
    problem = build_problem(
        study, controller="mrac", objective="drift", jit=False, drift_from="theta0"
    )
    # the same certificate re-checked for the drift objective
    got = recheck_adaptive(problem, mrac[1])
    assert got.ok, got.reason
    delta = np.asarray(mrac[1].details["delta_bound"])
    assert got.bound == pytest.approx(float(np.linalg.norm(delta)), rel=1e-9)
    found = solve_ocp(problem, budget=8, starts=1, seed=1)
    assert 0 < found.best_value <= got.bound


def test_no_adaptation_gives_the_frozen_loop_l1_norm(study: Any) -> None:
    # the study wants Gamma > 0: 1e-300 is no adaptation in every digit
    still = with_overrides(study, {"mrac.gamma": [1e-300, 1e-300, 1e-300, 1e-300]})
    problem = build_problem(still, controller="mrac", objective="peak", jit=False)
    cert = adaptive_bound(problem)
    assert cert.certified and cert.bound is not None, cert.reason
    fixed = build_problem(study, controller="fixed", objective="peak", jit=False)
    lin = bounds.linearise(fixed.loop)
    assert lin is not None
    exact = bounds.l1_continuous(lin, horizon=HORIZON) * problem.dbar
    assert exact <= cert.bound <= exact * (1 + 1e-6)
    assert max(cert.details["delta_bound"]) < 1e-290


@pytest.mark.parametrize(
    ("override", "dbar"), [({"mrac.gamma": [1.0e5, 1.0e5, 1.0e5, 1.0e5]}, 1.0), ({}, 400.0)]
)
def test_violated_assumptions_give_null_with_reason(
    study: Any, override: dict[str, Any], dbar: float
) -> None:
    problem = build_problem(
        with_overrides(study, override), controller="mrac", objective="peak", dbar=dbar, jit=False
    )
    cert = adaptive_bound(problem)
    assert cert.bound is None and not cert.certified
    assert cert.reason is not None and "diverges" in cert.reason


def test_recheck_rejects_tampered_certificates(mrac: tuple[Any, BoundCertificate]) -> None:
    problem, cert = mrac
    arrays = dict(cert.arrays)
    arrays["lam_phi_1_plus"] = arrays["lam_phi_1_plus"] * 0.5  # a multiplier made too small
    got = recheck_adaptive(problem, replace(cert, arrays=arrays))
    assert not got.ok and got.status == CHECK_FAILED and "exact check" in got.reason
    arrays = dict(cert.arrays)
    arrays["claimed"] = arrays["claimed"] * np.r_[0.9, 1, 1, 1, 1]  # delta_1 claimed too small
    got = recheck_adaptive(problem, replace(cert, arrays=arrays))
    assert not got.ok and got.status == CHECK_FAILED and "post-fixed point" in got.reason
    other = problem.with_dbar(2 * problem.dbar)
    assert not recheck_adaptive(other, cert).ok


def test_model_is_the_loop(study: Any) -> None:
    # the proof itself, and its failures, are tested in test_model.py
    loop = build_problem(study, controller="mrac", jit=False).loop
    assert model_matches(loop) is None
    setup = {**loop.setup, "controller": {**loop.setup["controller"], "gamma": [9.0, 9, 9, 9]}}
    assert isinstance(model_matches(replace(loop, setup=setup)), Failed)  # not the ODE: caught
    model = build_model(loop)
    assert not isinstance(model, Failed)
    assert model.active == (0, 1, 2) and "phi_4" not in model.states


def test_affine_multipliers_embed_exactly_in_the_piecewise_storage(study: Any) -> None:
    """The affine storage's multipliers, written on 5 pieces, pass the exact check of the 5-piece
    inequalities and give the same largest node value (second method: the 1-piece formula)."""
    from workbench.worstcase.certify.adaptive.claim import embedded, search_c
    from workbench.worstcase.certify.adaptive.dissipation import check_rate, node_values
    from workbench.worstcase.certify.adaptive.excursion import weights

    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    got = search_c(problem.loop, 0.0, problem.dbar, problem.horizon)
    assert not isinstance(got, Failed) and got.claimed is not None
    U = np.array(weights(got.model, got.claimed, problem.dbar, ball=False), float)
    X = float(got.xcoef @ U)
    for (nm, sign), r in got.rates.items():
        five = embedded(r, 5)
        assert five.P.shape[0] == 6 and five.lam.shape[0] == 5
        assert check_rate(got.model, nm, sign, five.P, five.lam, five.nu, got.PL, problem.horizon)
        one = max(node_values(r.lam, r.nu, U**2, X**2, problem.horizon))
        assert max(node_values(five.lam, five.nu, U**2, X**2, problem.horizon)) == pytest.approx(
            one, rel=1e-12
        )


def test_a_worse_solver_answer_keeps_the_prior_multipliers(study: Any) -> None:
    """_solve_rates keeps, per regressor and sign, whichever of the solver's answer and the prior
    bounds better at the weights: a solver that returns scaled-up multipliers is overruled."""
    from workbench.worstcase.certify.adaptive.claim import _solve_rates, search_c
    from workbench.worstcase.certify.adaptive.excursion import Rates, weights

    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    got = search_c(problem.loop, 0.0, problem.dbar, problem.horizon)
    assert not isinstance(got, Failed) and got.claimed is not None
    prior = dict(got.rates)
    U = np.array(weights(got.model, got.claimed, problem.dbar, ball=False), float)

    class Worse:
        horizon = problem.horizon

        def __init__(self, factor: float) -> None:
            self.factor = factor

        def solve_many(self, requests: Any, *_a: Any) -> list[tuple[Any, None]]:
            out = []
            for nm, sign, _quick in requests:
                r = prior[(nm, sign)]
                out.append(((r.P * self.factor, r.lam * self.factor, r.nu * self.factor), None))
            return out

    assert _solve_rates(got, Worse(2.0), U, prior) is None  # type: ignore[arg-type]
    assert all(got.rates[k] is prior[k] for k in prior)
    assert _solve_rates(got, Worse(0.5), U, prior) is None  # type: ignore[arg-type]
    assert all(isinstance(got.rates[k], Rates) and got.rates[k] is not prior[k] for k in prior)
    assert _solve_rates(got, Worse(2.0), U) is None  # type: ignore[arg-type]  # no prior: taken
    assert all(got.rates[k] is not prior[k] for k in prior)


def test_every_model_of_one_shape_shares_one_data_layout(study: Any) -> None:
    """RateSolvers of one shape share one layout of CLARABEL's data, whatever their model;
    another storage length gets its own. A solve through the shared layout, after another
    model's, gives the bits of a solve through a layout built afresh, and passes the exact
    check (its numbers are the model's, not the earlier one's)."""
    from workbench.worstcase.certify.adaptive import rate_solver
    from workbench.worstcase.certify.adaptive.dissipation import check_rate, lyapunov_weight
    from workbench.worstcase.certify.adaptive.rate_solver import RateSolver

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    one, other = build_model(problem.loop, Fraction(9, 10)), build_model(problem.loop, 1)
    assert not isinstance(one, Failed) and not isinstance(other, Failed)
    assert not np.array_equal(one.Af, other.Af)
    PL1, _ = lyapunov_weight(one.Af)
    PL2, _ = lyapunov_weight(other.Af)
    T = problem.horizon
    first = RateSolver(one, PL1, horizon=T, segments=1)
    assert RateSolver(one, PL1, horizon=T, segments=2).shape is not first.shape
    nm = one.phi_names()[0]
    U = np.array([problem.dbar, 0.01 * problem.dbar, 0.05])
    assert first.solve(nm, 1, U, 0.1) is not None
    again = RateSolver(other, PL2, horizon=T, segments=1)  # a new solver object, as below
    assert again.shape is first.shape
    got = again.solve(nm, 1, U, 0.1)
    assert got is not None
    assert check_rate(other, nm, 1, *got, PL2, T)
    assert not check_rate(other, nm, 1, got[0], got[1] * 0.0, got[2], PL2, T)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rate_solver, "_SHAPES", type(rate_solver._SHAPES)())
        fresh = RateSolver(other, PL2, horizon=T, segments=1)
        assert fresh.shape is not first.shape
        alone = fresh.solve(nm, 1, U, 0.1)
    assert alone is not None
    for a, b in zip(got, alone, strict=True):
        assert np.array_equal(a, b)


def test_a_batch_on_two_threads_gives_the_answers_of_one_solve_at_a_time(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """RateSolver.solve_many on two threads (taking requests as they become free) against
    solve() called one LMI at a time on a fresh solver (second computation): the same answers,
    bit for bit and in order, for every regressor and sign, a quick one among them; each passes
    the exact check. An error raised on the helper thread reaches the caller."""
    from workbench.runtime.threads import VARIABLE
    from workbench.worstcase.certify.adaptive.dissipation import check_rate, lyapunov_weight
    from workbench.worstcase.certify.adaptive.rate_solver import RateSolver

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    model = build_model(problem.loop, Fraction(9, 10))
    assert not isinstance(model, Failed)
    PL, _ = lyapunov_weight(model.Af)
    T = problem.horizon
    U = np.array([problem.dbar, 0.01 * problem.dbar, 0.05])
    requests = [
        (nm, sign, nm == model.phi_names()[-1]) for nm in model.phi_names() for sign in (1, -1)
    ]
    assert len(requests) >= 4
    monkeypatch.setenv(VARIABLE, "2")
    import threading

    threads: list[str] = []
    real = StorageShape.solve

    def gated(helper_does: Any) -> Any:
        """A solve whose calling thread waits, before its first LMI, for the helper's first,
        so that both threads take requests."""
        helper = threading.Event()

        def run(shape: Any, data: Any, options: Any) -> Any:
            if threading.current_thread() is threading.main_thread():
                helper.wait(60.0)
                threads.append("main")
            else:
                threads.append("helper")
                helper.set()
                helper_does()
            return real(shape, data, options)

        return run

    monkeypatch.setattr(StorageShape, "solve", gated(lambda: None))
    batch = RateSolver(model, PL, horizon=T, segments=2).solve_many(requests, U, 0.1)
    assert {"main", "helper"} <= set(threads)  # both threads solved
    one = RateSolver(model, PL, horizon=T, segments=2)
    for (nm, sign, quick), (got, violated) in zip(requests, batch, strict=True):
        alone = one.solve(nm, sign, U, 0.1, quick=quick)
        assert got is not None and alone is not None and violated is None
        for a, b in zip(got, alone, strict=True):
            assert np.array_equal(a, b)
        assert check_rate(model, nm, sign, *got, PL, T)

    def fail() -> None:
        raise RuntimeError("helper thread failed")

    monkeypatch.setattr(StorageShape, "solve", gated(fail))
    with pytest.raises(RuntimeError, match="helper thread failed"):
        RateSolver(model, PL, horizon=T, segments=2).solve_many(requests, U, 0.1)


def test_the_storage_is_solved_unequilibrated_first_and_a_refused_answer_falls_back(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first solve runs CLARABEL without its equilibration and unrefined; an answer that the
    float screen refuses there is solved again unequilibrated with CLARABEL's refinement, whose
    answer is kept and passes the exact check; one refused there too is solved so once more at
    a larger margin (WIDER), then in balanced coordinates (BALANCED: unrefined, refined, refined
    at 1e-7, equilibrated at 1e-7), then goes to the equilibrated chain. With *quick*, one
    attempt of that chain follows at most."""
    from workbench.worstcase.certify.adaptive import storage_program
    from workbench.worstcase.certify.adaptive.dissipation import check_rate, lyapunov_weight
    from workbench.worstcase.certify.adaptive.rate_solver import RateSolver

    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    model = build_model(problem.loop)
    assert not isinstance(model, Failed)
    PL, _ = lyapunov_weight(model.Af)
    solver = RateSolver(model, PL, horizon=problem.horizon, segments=1)
    nm = model.phi_names()[0]
    U = np.array([problem.dbar, 0.01 * problem.dbar, 0.0])
    asked: list[Any] = []
    real, real_direct = storage_program.solve, StorageShape.solve

    def spy(prob: Any, name: str, **opts: Any) -> None:  # the solves through cvxpy (SCS)
        asked.append(
            (name, opts.get("equilibrate_enable"), opts.get("iterative_refinement_enable"))
        )
        real(prob, name, **opts)

    def spy_direct(shape: Any, data: Any, options: Any) -> Any:  # CLARABEL's
        asked.append(
            (
                "CLARABEL",
                options.get("equilibrate_enable"),
                options.get("iterative_refinement_enable"),
            )
        )
        return real_direct(shape, data, options)

    monkeypatch.setattr(storage_program, "solve", spy)
    monkeypatch.setattr(StorageShape, "solve", spy_direct)
    got = solver.solve(nm, 1, U, 0.1)
    first = ("CLARABEL", False, False)  # (solver, equilibrated, refined)
    refined = ("CLARABEL", False, True)
    equilibrated = ("CLARABEL", True, True)
    assert got is not None and asked == [first]
    assert solver.violated is None
    screen = RateSolver.violation
    calls = {"n": 0}

    def first_refused(self: Any, *a: Any) -> float:
        calls["n"] += 1
        return 1.0 if calls["n"] == 1 else screen(self, *a)

    monkeypatch.setattr(RateSolver, "violation", first_refused)
    asked.clear()
    again = solver.solve(nm, 1, U, 0.1)
    assert asked == [first, refined]
    assert again is not None and check_rate(model, nm, 1, *again, PL, problem.horizon)
    monkeypatch.setattr(RateSolver, "violation", lambda *_a: 1.0)  # every answer refused
    asked.clear()
    assert solver.balancing is not None
    balanced = [first, refined, refined, equilibrated]  # refined twice: at 1e-9 and 1e-7
    assert solver.solve(nm, 1, U, 0.1, quick=True) is None
    assert asked == [first, refined, refined, *balanced, equilibrated]
    assert solver.violated == 1.0
    asked.clear()
    assert solver.solve(nm, 1, U, 0.1) is None  # the chain stops at its first refused answer
    assert asked == [first, refined, refined, *balanced, equilibrated]  # refined twice: WIDER


def test_flint_and_fractions_rechecks_agree_on_real_and_tampered_multipliers(
    mrac: tuple[Any, BoundCertificate],
) -> None:
    """The dissipation check on flint rationals against the same inequalities over Fractions
    (second computation): the same verdict on the certificate's multipliers and on scaled,
    shifted and zeroed ones (some pass, some fail)."""
    from fractions import Fraction

    from workbench.bench.adaptive import check_rate_fractions
    from workbench.worstcase.certify.adaptive.dissipation import check_rate

    problem, cert = mrac
    assert cert.certified
    model = build_model(problem.loop, Fraction(cert.details["c"]))
    assert not isinstance(model, Failed)
    arr = cert.arrays
    verdicts = []
    for nm in model.phi_names():
        for sign in (1, -1):
            key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
            P, lam, nu = arr[f"P_{key}"], arr[f"lam_{key}"], arr[f"nu_{key}"]
            for Pt, lt, nt in (
                (P, lam, nu),
                (P, lam * 0.999, nu),
                (P, lam * 2.0, nu * 2.0),
                (P * 1.001, lam, nu),
                (P, lam, nu * 0.0),
                (P + 1e-3 * np.eye(P.shape[1]), lam, nu),
            ):
                a = check_rate(model, nm, sign, Pt, lt, nt, arr["P_L"], problem.horizon)
                b = check_rate_fractions(model, nm, sign, Pt, lt, nt, arr["P_L"], problem.horizon)
                assert a == b
                verdicts.append(a)
    assert True in verdicts and False in verdicts


def test_a_search_repeated_after_others_gives_the_same_numbers_bit_for_bit(study: Any) -> None:
    """The compiled problems are shared across searches, the solver state is not: a search run
    again after searches at other dbar gives the very same multipliers and claimed point."""
    from workbench.worstcase.certify.adaptive.claim import search_c

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    loop, T = problem.loop, problem.horizon
    first = search_c(loop, 0.9, problem.dbar, T)  # a loop where CLARABEL's reused state shows
    search_c(loop, 0.9, 0.5 * problem.dbar, T)
    again = search_c(loop, 0.9, problem.dbar, T)
    assert not isinstance(first, Failed) and not isinstance(again, Failed)
    assert first.claimed is not None and again.claimed is not None
    assert np.array_equal(first.claimed, again.claimed)
    assert first.rates.keys() == again.rates.keys()
    for k, r in first.rates.items():
        s = again.rates[k]
        assert np.array_equal(r.P, s.P) and np.array_equal(r.lam, s.lam)
        assert np.array_equal(r.nu, s.nu)


def test_validated_l1_tables_are_enclosed_once_per_model(
    study: Any, mrac: tuple[Any, BoundCertificate], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The frozen loop at theta(0) is the same at every dbar: its validated l1 table is
    enclosed once per process and read back equal (every ball the same), and a different
    model or horizon is enclosed afresh."""
    from workbench.worstcase.certify.adaptive import recheck

    loop = build_problem(study, controller="mrac", objective="peak", jit=False).loop
    model = build_model(loop)
    assert not isinstance(model, Failed)
    from flint import ctx

    monkeypatch.setattr(recheck, "_L1_TABLES", {})
    monkeypatch.setattr(ctx, "prec", recheck.PRECISION)  # the re-check's working precision
    computed: list[float] = []
    table = recheck._l1_table

    def counted(m: Any, horizon: float) -> Any:
        computed.append(horizon)
        return table(m, horizon)

    monkeypatch.setattr(recheck, "_l1_table", counted)
    first = recheck._l1_validated(model, HORIZON)
    again = recheck._l1_validated(model, HORIZON)
    assert computed == [HORIZON]
    assert not isinstance(first, Failed) and not isinstance(again, Failed)
    fresh = table(model, HORIZON)  # a second computation, not through the table
    assert not isinstance(fresh, Failed)
    for name, row in fresh.items():
        assert (
            [str(v) for v in again[name]] == [str(v) for v in row] == [str(v) for v in first[name]]
        )
    key = next(iter(again))
    again[key][0] = None  # the caller's copy: the kept table is untouched
    kept = recheck._l1_validated(model, HORIZON)
    assert not isinstance(kept, Failed)
    assert [str(v) for v in kept[key]] == [str(v) for v in first[key]]
    recheck._l1_validated(model, HORIZON / 2)
    other = build_model(
        build_problem(study, controller="mrac_smc", objective="peak", jit=False).loop, 0.9
    )
    assert not isinstance(other, Failed)
    recheck._l1_validated(other, HORIZON)
    assert computed == [HORIZON, HORIZON / 2, HORIZON]
    # a certificate re-checked at another dbar reads the kept table and still passes
    problem, cert = mrac
    assert cert.certified
    n = len(computed)
    assert recheck_adaptive(problem, cert).ok
    assert len(computed) == n


@pytest.mark.slow
def test_the_early_stop_of_the_re_solves_is_as_tight_as_every_re_solve(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """mrac_smc (the scan of c re-solves its multipliers): with STOP_GAIN the certificate is no
    looser than KEEP against the search that re-solves every round (STOP_GAIN = 0), with no more
    LMI solves, and both re-check."""
    from workbench.worstcase.certify.adaptive import claim, rate_solver

    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    calls: list[int] = []
    solve = rate_solver.RateSolver.solve

    def counted(self: Any, *args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(rate_solver.RateSolver, "solve", counted)
    stopped = adaptive_bound(problem)
    n_stopped = len(calls)
    calls.clear()
    monkeypatch.setattr(claim, "STOP_GAIN", 0.0)
    full = adaptive_bound(problem)
    assert stopped.certified and full.certified, (stopped.reason, full.reason)
    assert stopped.bound is not None and full.bound is not None
    assert stopped.bound <= full.bound * (1 + claim.KEEP)
    assert n_stopped <= len(calls)
    assert recheck_adaptive(problem, stopped).ok


def test_the_c_scan_adds_the_vertex_of_its_parabola_only_where_it_refines() -> None:
    """parabola_vertex on exact parabolas (the vertex is known), and where it must decline."""
    from workbench.worstcase.certify.adaptive.c_scan import parabola_vertex

    def scan(f, cs=(0.5, 0.8, 0.9, 1.0)):
        return [(c, f(c)) for c in cs]

    # the truth plant's shape: best at the grid's end, the minimum inside the first gap
    assert parabola_vertex(scan(lambda c: 0.044 + 0.3 * (c - 0.646) ** 2)) == 0.646
    assert parabola_vertex(scan(lambda c: 1.0 + (c - 0.7) ** 2)) == 0.7
    # the truth plant's float peaks themselves (the fixed point's, not a parabola)
    truth = [(0.5, 0.049251046), (0.8, 0.049452064), (0.9, 0.053007575), (1.0, 0.057057915)]
    assert parabola_vertex(truth) == 0.646
    # no refinement: a vertex next to a scanned c, outside the points, concave, too small a
    # gain, or fewer than three points that closed
    assert parabola_vertex(scan(lambda c: (c - 0.905) ** 2)) is None
    assert parabola_vertex(scan(lambda c: (c - 1.3) ** 2)) is None
    assert parabola_vertex(scan(lambda c: -((c - 0.7) ** 2))) is None
    assert parabola_vertex(scan(lambda c: 1.0 + 1e-3 * (c - 0.65) ** 2)) is None
    assert parabola_vertex([(0.5, 1.0), (0.8, 0.5)]) is None


def test_below_the_grid_the_largest_closing_c_is_narrowed_by_halving() -> None:
    """below_grid on a fake scan that closes on [0.15, 0.33]: 0.4 fails, 0.3 closes, then the
    gap (0.3, 0.4) is halved twice (0.35 fails, 0.325 closes); nothing at or above the grid."""
    from workbench.worstcase.certify.adaptive.c_scan import FALLBACK_C, below_grid

    tried: list[float] = []

    def try_c(c: float) -> bool:
        tried.append(c)
        return 0.15 <= c <= 0.33

    below_grid(try_c, 0.5)
    assert tried == [0.4, 0.3, 0.35, 0.325]
    tried.clear()
    below_grid(lambda c: tried.append(c) or False, 0.5)  # nothing closes: every fallback tried
    assert tried == list(FALLBACK_C)
    tried.clear()
    below_grid(try_c, 0.3)  # only the fallbacks below the grid's lowest c
    assert tried[0] == 0.2


@pytest.mark.slow
def test_a_strongly_sliding_design_is_certified_below_the_grid() -> None:
    """A design of the coverage benchmark (eta a = 3.7) on which the single fixed point diverges
    at every c of the grid: certified at a c below it, re-checked, above the peak a search finds
    (0.0510 against 0.11455 measured: loose, where there was no bound)."""
    from workbench.design.space import apply
    from workbench.worstcase.search.driver import run_method

    values = {"p0": 0.8738, "zeta_m": 0.0905, "omega_m": 10.04987562112089, "lam": 6.597,
              "eta": 1.082, "a": 3.444, "gamma_scale": 0.778, "theta0_scale": 1.0}  # fmt: skip
    study = apply(load_study(), values)
    cert = adaptive_bound(build_problem(study, controller="mrac_smc", jit=False))
    assert cert.certified and cert.details["recheck"]["reason"] is None
    scan = cert.details["scan"]
    assert all(e["peak"] is None for e in scan if e["c"] >= 0.5)  # the grid: none closes
    assert float(Fraction(cert.details["c"])) < 0.5
    found = run_method(build_problem(study, controller="mrac_smc"), "ocp", budget=60, starts=1,
                       quiet=True).best_value  # fmt: skip
    assert 0.0 < found <= cert.bound
