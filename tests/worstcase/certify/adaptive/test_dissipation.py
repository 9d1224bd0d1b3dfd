"""The float screen of the dissipation LMIs' answers agrees with the exact check: an answer it
passes is proven, an answer made infeasible is refused before any exact arithmetic."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from workbench.worstcase.certify.adaptive import attempts
from workbench.worstcase.certify.adaptive import dissipation as ds
from workbench.worstcase.certify.adaptive import rate_solver as rsolve

HORIZON = 2.5


@pytest.fixture(scope="module")
def solver(storage_model: Any) -> Any:
    model, PL, horizon = storage_model
    assert horizon == HORIZON
    return model, PL, rsolve.RateSolver(model, PL, horizon=HORIZON, segments=4)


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


def _value(got: Any, U: np.ndarray, X: float) -> float:
    _, lam, nu = got
    return max(ds.node_values(lam, nu, U**2, X**2, HORIZON))


def test_the_unrefined_first_solve_bounds_as_tightly_as_the_refined_default(
    solver: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """FIRST (no iterative refinement, regularisation 1e-10): proven, and its bound within the
    solver's accuracy of CLARABEL's own refined solve of the same LMI (on the paper study's
    storages measured lower, here 7e-7 higher)."""
    model, PL, _ = solver
    U, X = np.array([1.0, 0.01, 0.05]), 0.5
    first = rsolve.RateSolver(model, PL, horizon=HORIZON, segments=4).solve("phi_1", -1, U, X)
    assert first is not None and ds.check_rate(model, "phi_1", -1, *first, PL, HORIZON)
    defaults = (
        attempts.FIRST[0],
        attempts.FIRST[1],
        {"equilibrate_enable": False, **attempts._DEFAULTS},
    )
    monkeypatch.setattr(attempts, "FIRST", defaults)
    refined = rsolve.RateSolver(model, PL, horizon=HORIZON, segments=4).solve("phi_1", -1, U, X)
    assert refined is not None
    assert _value(first, U, X) <= _value(refined, U, X) * (1 + 1e-4)


def test_a_fallback_solves_with_clarabels_defaults(
    solver: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where FIRST fails, REFINED (unequilibrated, as FIRST) solves with CLARABEL's defaults,
    not FIRST's settings, then WIDER (the same at a larger margin); then the attempts in
    balanced coordinates and the equilibrated chain, also with the defaults. The settings are
    read from the solver object CLARABEL is built with."""
    import clarabel

    model, PL, _ = solver
    rs = rsolve.RateSolver(model, PL, horizon=HORIZON, segments=4)
    U, X = np.array([1.0, 0.01, 0.05]), 0.5
    assert rs.solve("phi_2", 1, U, X) is not None  # FIRST
    real = rs._attempt
    built = clarabel.DefaultSolver
    used: list[dict[str, Any]] = []

    def recording(*args: Any) -> Any:
        settings = args[-1]
        used.append(
            {
                "refinement": settings.iterative_refinement_enable,
                "regularisation": settings.static_regularization_constant,
                "equilibrate": settings.equilibrate_enable,
            }
        )
        return built(*args)

    monkeypatch.setattr(clarabel, "DefaultSolver", recording)

    def refuse(skip: tuple[Any, ...]) -> Any:
        def attempt(*args: Any, **kwargs: Any) -> Any:
            options = args[-1]
            if any(options is entry[2] for entry in skip):
                return None  # as if this attempt had failed: the next one follows
            return real(*args, **kwargs)

        return attempt

    defaults = {"refinement": True, "regularisation": 1e-8}
    balanced = attempts.BALANCED
    for skip, equilibrate in (
        ((attempts.FIRST,), False),
        ((attempts.FIRST, attempts.REFINED), False),  # WIDER: REFINED's at a larger margin
        # in balanced coordinates: FIRST's and REFINED's settings, then REFINED's at 1e-7
        ((attempts.FIRST, attempts.REFINED, attempts.WIDER), False),
        ((attempts.FIRST, attempts.REFINED, attempts.WIDER, balanced[2]), True),
    ):
        used.clear()
        monkeypatch.setattr(rs, "_attempt", refuse(skip))
        got = rs.solve("phi_2", 1, U, X)
        assert got is not None and ds.check_rate(model, "phi_2", 1, *got, PL, HORIZON)
        assert used and used[0] == {**defaults, "equilibrate": equilibrate}


@pytest.fixture(scope="module")
def user_storage(user_plant: Any, mrac_storage: Any) -> tuple[Any, np.ndarray]:
    """mrac on the two-mode plant over the worst-case study's 20 s: its adaptive model (5 of
    its states span the reachable subspace) and Lyapunov weight."""
    return mrac_storage(user_plant)


def test_on_a_badly_scaled_plant_only_proven_answers_pass_the_screen(
    user_storage: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On the two-mode plant the solver's answers can violate their inequalities by a hair in
    floats, and the exact check refuses every such answer. Every attempt's answer the screen
    passes is proven exactly, and so is what a solve returns. The weights are those of the
    single fixed point's first round there; measured: for phi_2 with the sign -1 the first
    attempt fails, the next three answer with violations of 8.4e-7, 4.3e-7 and 1.9e-10, and a
    screen at 1e-8 had kept the last, which the exact check refuses."""
    model, PL = user_storage
    horizon = 20.0
    rs = rsolve.RateSolver(model, PL, horizon=horizon, segments=1)
    answers: list[Any] = []
    real = rs._attempt

    def recording(*args: Any, **kwargs: Any) -> Any:
        got = real(*args, **kwargs)
        if got is not None:
            answers.append(got)
        return got

    monkeypatch.setattr(rs, "_attempt", recording)
    U, X = np.array([1.0, 0.01, 0.0]), 0.3324435220065697
    solved = 0
    for phi in model.phi_names():
        for sign in (1, -1):
            answers.clear()
            got = rs.solve(phi, sign, U, X)
            M = sign * ds.quadratic_form(model, phi, exact=False)
            for answer in answers:  # the screen passes exactly the proven ones
                if rs.violation(M, *answer) <= ds.VIOLATION:
                    assert ds.check_rate(model, phi, sign, *answer, PL, horizon)
            if got is not None:
                solved += 1
                assert rs.violation(M, *got) <= ds.VIOLATION
                assert ds.check_rate(model, phi, sign, *got, PL, horizon)
    assert solved >= 3  # measured: four of the six (the other two refused by every attempt)


def test_on_random_two_mode_plants_the_screen_passes_only_proven_answers(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Property: on random two-mode plants (drawn as ``workbench bench --only certified_plants``
    draws them; both adaptive loops, every regressor and sign, one storage piece over 20 s),
    every answer of every solver attempt that the float screen passes
    is proven by the exact check. Measured: 72 answers pass it, all proven (60 before the
    attempts in balanced coordinates); with the screen at 1e-8 instead (and before those), 67
    passed it and 19 of them failed the exact check."""
    from fractions import Fraction

    from workbench.bench.plants import plant_from, two_mode_plant
    from workbench.control.loop import build_closed_loop
    from workbench.study.model import load_study
    from workbench.worstcase.certify.adaptive.model import build_model
    from workbench.worstcase.certify.certificate import Failed

    rng = np.random.default_rng(20261225)
    study = load_study()
    checked = 0
    answers: list[Any] = []  # every attempt's answer of the solve under way
    for _ in range(6):
        plant = plant_from(two_mode_plant(rng))
        for controller, c in (("mrac", Fraction(0)), ("mrac_smc", Fraction(9, 10))):
            model = build_model(build_closed_loop(study, controller=controller, plant=plant), c)
            if isinstance(model, Failed):
                continue
            PL, alpha = ds.lyapunov_weight(model.Af)
            if not alpha > 0:
                continue
            rs = rsolve.RateSolver(model, PL, horizon=20.0, segments=1)
            real = rs._attempt

            def recording(*args: Any, _real: Any = real, **kwargs: Any) -> Any:
                got = _real(*args, **kwargs)
                if got is not None:
                    answers.append(got)
                return got

            monkeypatch.setattr(rs, "_attempt", recording)
            for phi in model.phi_names():
                for sign in (1, -1):
                    answers.clear()
                    rs.solve(phi, sign, np.array([1.0, 0.01, 0.05]), 0.3)
                    M = sign * ds.quadratic_form(model, phi, exact=False)
                    for answer in answers:
                        if rs.violation(M, *answer) <= ds.VIOLATION:
                            assert ds.check_rate(model, phi, sign, *answer, PL, 20.0)
                            checked += 1
    assert checked >= 30  # measured: 72 (60 before the attempts in balanced coordinates)
