"""Balanced coordinates for the storage LMIs: the transformation balances (both Gramians equal
and diagonal), a storage of the new coordinates mapped back satisfies the model's inequalities
exactly when it satisfies the new ones, and on a plant whose storage LMI CLARABEL cannot solve in
the model's coordinates it solves in balanced ones, with an answer the exact check proves."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.linalg as sla

from workbench.worstcase.certify.adaptive import attempts, balance
from workbench.worstcase.certify.adaptive import dissipation as ds
from workbench.worstcase.certify.adaptive import rate_solver as rsolve


def _stable(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.normal(size=(n, n))
    return A - (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(n)


def test_the_transformation_makes_both_gramians_the_same_diagonal() -> None:
    """Second computation: the Gramians of the transformed system, solved afresh, are equal and
    diagonal (Moore's balanced realisation), to the Lyapunov solver's accuracy."""
    rng = np.random.default_rng(3)
    for n, m, p in ((4, 2, 1), (7, 3, 4)):
        A, B, C = _stable(rng, n), rng.normal(size=(n, m)), rng.normal(size=(p, n))
        T = balance.balancing(A, B, C)
        assert T is not None
        Ti = np.linalg.inv(T)
        Ab, Bb, Cb = Ti @ A @ T, Ti @ B, C @ T
        Wc = sla.solve_continuous_lyapunov(Ab, -Bb @ Bb.T)
        Wo = sla.solve_continuous_lyapunov(Ab.T, -Cb.T @ Cb)
        size = float(np.max(np.abs(Wc)))
        assert np.max(np.abs(Wc - Wo)) <= 1e-8 * size
        assert np.max(np.abs(Wc - np.diag(np.diag(Wc)))) <= 1e-8 * size
        assert np.all(np.diag(Wc) > 0)


def test_no_transformation_for_an_unstable_or_unreached_system() -> None:
    A = np.diag([-1.0, 0.5])
    assert balance.balancing(A, np.ones((2, 1)), np.ones((1, 2))) is None
    # the second state is reached by no input: its Gramian is singular
    A = np.diag([-1.0, -2.0])
    assert balance.balancing(A, np.array([[1.0], [0.0]]), np.ones((1, 2))) is None


def test_a_storage_mapped_back_satisfies_the_congruent_inequality() -> None:
    """For any storage P_xi: the model's LMI block at T^-T P_xi T^-1 is diag(T, I)^-T times
    the balanced block at P_xi times diag(T, I)^-1 (the same eigenvalue signs), computed both
    ways."""
    rng = np.random.default_rng(5)
    n, m = 5, 3
    A, B, C = _stable(rng, n), rng.normal(size=(n, m)), rng.normal(size=(2, n))
    PL = np.eye(n)
    M = rng.normal(size=(n + m, n + m))
    M = M + M.T
    forms = np.array([M * 0.5, -M])
    T = balance.balancing(A, B, C)
    assert T is not None
    Ab, Bb, PLb, Mb, Gb = balance.transform(T, A, B, PL, M, forms)
    assert Gb is not None
    Pb = rng.normal(size=(2, n, n))
    Pb = Pb + np.swapaxes(Pb, 1, 2)
    P = balance.restore(T, Pb)
    lam = rng.uniform(0.1, 1.0, m)
    E = sla.block_diag(T, np.eye(m))
    Ei = np.linalg.inv(E)

    def block(
        A_: np.ndarray, B_: np.ndarray, Pj: np.ndarray, dP: np.ndarray, M_: np.ndarray
    ) -> Any:
        return np.block([[dP + A_.T @ Pj + Pj @ A_, Pj @ B_], [B_.T @ Pj, -np.diag(lam)]]) + M_

    model_block = block(A, B, P[0], P[1] - P[0], M)
    balanced_block = block(Ab, Bb, Pb[0], Pb[1] - Pb[0], Mb)
    size = float(np.max(np.abs(model_block)))
    assert np.max(np.abs(model_block - Ei.T @ balanced_block @ Ei)) <= 1e-10 * size
    assert np.max(np.abs(forms[1] - Ei.T @ Gb[1] @ Ei)) <= 1e-10 * float(np.max(np.abs(M)))
    assert np.max(np.abs(PL - np.linalg.inv(T).T @ PLb @ np.linalg.inv(T))) <= 1e-10


@pytest.fixture(scope="module")
def hard_storage(mrac_storage: Any) -> tuple[Any, np.ndarray]:
    """mrac on the random two-mode plant of index 4 of ``workbench bench --only
    certified_plants`` (seed 7): its adaptive model and Lyapunov weight."""
    from workbench.bench.plants import PLANTS, SEED, plant_from, plant_parameters

    return mrac_storage(plant_from(plant_parameters(PLANTS, SEED)[4]))


def test_a_storage_lmi_unsolved_in_the_models_coordinates_is_proven_in_balanced_ones(
    hard_storage: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first storage LMI of that plant's single fixed point (phi_1, sign +1, one piece over
    20 s, the first round's weights): every attempt in the model's coordinates fails or is
    refused by the float screen; the chain's attempts in balanced coordinates answer, and the
    answer passes the exact check. Measured: every answer in the model's coordinates is a
    NumericalError or violates its inequalities by 3e-4; in balanced ones the first attempt
    gives no proven answer and the second (REFINED's settings) is proven."""
    model, PL = hard_storage
    horizon = 20.0
    U, X = np.array([1.0, 0.01, 0.0]), 13.324317504239222
    rs = rsolve.RateSolver(model, PL, horizon=horizon, segments=1)
    assert rs.balancing is not None
    real = rs._attempt
    outcomes: list[tuple[bool, bool]] = []  # (balanced, proven answer)
    M = ds.quadratic_form(model, "phi_1", exact=False)

    def recording(*args: Any, **kwargs: Any) -> Any:
        got = real(*args, **kwargs)
        proven = got is not None and rs.violation(M, *got) <= ds.VIOLATION
        if proven:
            assert ds.check_rate(model, "phi_1", 1, *got, PL, horizon)
        outcomes.append((bool(kwargs.get("balanced")), proven))
        return got

    monkeypatch.setattr(rs, "_attempt", recording)
    got = rs.solve("phi_1", 1, U, X)
    assert got is not None and ds.check_rate(model, "phi_1", 1, *got, PL, horizon)
    assert outcomes[-1] == (True, True)  # the answer kept came from balanced coordinates
    assert not any(proven for balanced, proven in outcomes if not balanced)
    # and without the balanced attempts the chain gives no answer at all
    monkeypatch.setattr(attempts, "BALANCED", ())
    assert rsolve.RateSolver(model, PL, horizon=horizon, segments=1).solve("phi_1", 1, U, X) is None


def test_the_memory_moves_its_start_after_two_batches_and_back_after_one() -> None:
    """The order rule by itself: the start moves to the earliest attempt that proved an answer
    only after DEMOTE batches in a row proved none before it, back at once when an earlier one
    proves, and the attempts before the start are still tried, last."""
    memory = attempts.Memory()
    assert attempts.DEMOTE == 2
    assert memory.order(5) == [0, 1, 2, 3, 4]
    memory.learn([3, None, 4], 5)
    assert memory.start == 0  # one batch is not enough
    memory.learn([None, 2, 4], 5)
    assert memory.start == 2  # the earliest of both batches
    assert memory.order(5) == [2, 3, 4, 0, 1]
    memory.learn([None, None], 5)  # nothing proven: no information
    memory.learn([7, 9], 5)  # proven only after the first attempts: no information either
    assert memory.start == 2
    memory.learn([3, 1], 5)  # an attempt before the start proved one
    assert memory.start == 1 and memory.order(3) == [1, 2, 0]
    assert memory.order(1) == [0]  # a shorter chain (no balanced attempts) starts at 0


def test_once_the_first_attempt_fails_the_memory_prefers_the_balanced_refined_solve() -> None:
    """With *prefer* (REFINED in balanced coordinates): leaving FIRST goes there, not to the
    earliest attempt that proved one; an earlier attempt proving later does not move the start
    below it, and FIRST proving again resets everything."""
    memory = attempts.Memory()
    for _ in range(2):
        memory.learn([1, 2, None], 7, prefer=4)
    assert memory.start == 4 and memory.floor == 4
    assert memory.order(7) == [4, 5, 6, 0, 1, 2, 3]
    memory.learn([1, 5], 7, prefer=4)  # a wrapped attempt proved one: the start stays
    assert memory.start == 4
    for _ in range(2):
        memory.learn([6, 5], 7, prefer=4)  # nothing before 5: moves on, as without prefer
    assert memory.start == 5
    memory.learn([4], 7, prefer=4)
    assert memory.start == 4
    memory.learn([0, 6], 7, prefer=4)  # FIRST proves again
    assert memory.start == 0 and memory.floor == 0
    plain = attempts.Memory()  # a solver without balanced coordinates passes no prefer
    for _ in range(2):
        plain.learn([1, 2], 3)
    assert plain.start == 1 and plain.floor == 0


def test_past_the_first_attempt_a_start_that_proves_too_few_gives_way_to_the_next() -> None:
    """Once FIRST is left: a start whose attempt proves fewer than three quarters of a batch's
    LMIs for DEMOTE batches in a row gives way to the next attempt, which becomes the floor too
    (an earlier attempt proving does not bring it back); a batch where the start proves enough
    resets the count; the last first attempt stays; FIRST proving resets everything."""
    memory = attempts.Memory()
    for _ in range(2):
        memory.learn([1, 4, None], 7, prefer=4)
    assert memory.start == memory.floor == 4 and memory.weak == 0
    memory.learn([4, 4, 5, 4], 7, prefer=4)  # three of four: enough
    assert memory.start == 4 and memory.weak == 0
    memory.learn([4, 4, 5, None], 7, prefer=4)  # two of four: too few, once
    assert memory.start == 4 and memory.weak == 1
    memory.learn([4, 4, 4, 4], 7, prefer=4)  # enough again: the count restarts
    assert memory.weak == 0
    for _ in range(2):
        memory.learn([4, 5, 6, 1], 7, prefer=4)
    assert memory.start == memory.floor == 5 and memory.order(7) == [5, 6, 0, 1, 2, 3, 4]
    memory.learn([2, 6], 7, prefer=4)  # an attempt before the floor proved one
    assert memory.start == 5
    memory.learn([6, 6], 7, prefer=4)  # nothing before 6: the misses count, as before
    memory.learn([5, 6, 6, 6], 7, prefer=4)  # the start proved one of four
    assert memory.start == memory.floor == 6
    for _ in range(3):
        memory.learn([6, None, None, None], 7, prefer=4)
    assert memory.start == 6  # the last of the first attempts: nowhere further to go
    memory.learn([0, 6], 7, prefer=4)
    assert (memory.start, memory.floor, memory.weak) == (0, 0, 0)


def test_at_the_first_attempt_a_start_that_proves_fewer_than_half_gives_way_to_the_next() -> None:
    """At FIRST the bar is one half, not three quarters: proving half of a batch's LMIs keeps
    the start there; fewer than half for DEMOTE batches in a row moves it, and the floor, to the
    next attempt (REFINED), FIRST tried last; a batch at half or more resets the count; FIRST
    proving an answer that every attempt after it failed brings the start back; and the rule
    past FIRST then goes on from REFINED."""
    memory = attempts.Memory()
    for _ in range(3):
        memory.learn([0, 0, 3, None], 7, prefer=4)  # two of four: enough at FIRST
    assert (memory.start, memory.weak) == (0, 0)
    memory.learn([0, 1, 2, None], 7, prefer=4)  # one of four: too few, once
    assert (memory.start, memory.weak) == (0, 1)
    memory.learn([0, 0, 1, 2], 7, prefer=4)  # half again: the count restarts
    assert (memory.start, memory.weak) == (0, 0)
    for _ in range(2):
        memory.learn([0, 1, 2, 2, 1, None], 7, prefer=4)
    assert memory.start == memory.floor == 1 and memory.weak == 0
    assert memory.order(7) == [1, 2, 3, 4, 5, 6, 0]
    memory.learn([0, 1], 7, prefer=4)  # FIRST proved what every attempt after it failed
    assert (memory.start, memory.floor, memory.weak) == (0, 0, 0)
    for _ in range(2):
        memory.learn([0, 2, 2, 2], 7, prefer=4)
    assert memory.start == memory.floor == 1
    for _ in range(2):
        memory.learn([1, 2, 2, 2], 7, prefer=4)  # REFINED proves one of four: on to WIDER
    assert memory.start == memory.floor == 2


def test_remembered_scopes_one_memory_to_a_certificate() -> None:
    assert attempts.memory() is None
    with attempts.remembered() as outer:
        outer.start = 3
        with attempts.remembered() as inner:  # a certificate inside another shares its memory
            assert inner is outer
        assert attempts.memory() is outer
    assert attempts.memory() is None
    with attempts.remembered() as fresh:  # the next certificate starts afresh
        assert fresh.start == 0


def test_on_the_hard_plant_later_batches_begin_where_the_first_ones_were_proven(
    hard_storage: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Three rounds of the six LMIs of that plant (one piece over 20 s) inside a certificate's
    memory: the first two begin at FIRST and prove nothing before the balanced attempts; the
    third begins at REFINED in balanced coordinates (or at the earliest attempt that proved one,
    where that comes later), and every answer it returns still passes the exact check. Outside
    a memory every solve is given no order (the chain's own)."""
    model, PL = hard_storage
    horizon = 20.0
    U, X = np.array([1.0, 0.01, 0.0]), 13.324317504239222
    rs = rsolve.RateSolver(model, PL, horizon=horizon, segments=1)
    requests = [(phi, sign, False) for phi in model.phi_names() for sign in (1, -1)]
    orders: list[Any] = []  # per request: the order of the first attempts it was given
    proved: list[Any] = []  # per request: the index of the attempt that proved it
    real = rs._solve

    def spy(*args: Any) -> Any:
        orders.append(args[-1])
        got = real(*args)
        proved.append(got[1])
        return got

    monkeypatch.setattr(rs, "_solve", spy)
    with attempts.remembered() as memory:
        for _ in range(2):
            rs.solve_many(requests, U, X)
        assert orders[0] == list(range(rs._soft))
        earliest = min(i for i in proved if i is not None)
        assert earliest >= 3 and rs._prefer == 4  # REFINED in balanced coordinates
        assert memory.start == max(earliest, rs._prefer)
        orders.clear()
        got = rs.solve_many(requests, U, X)
        assert [o[0] for o in orders] == [memory.start] * len(requests)
    for (phi, sign, _), (answer, _) in zip(requests, got, strict=True):
        if answer is not None:
            assert ds.check_rate(model, phi, sign, *answer, PL, horizon)
    assert sum(answer is not None for answer, _ in got) == len(requests)  # measured: all six
    orders.clear()
    rs.solve_many(requests, U, X)  # outside a memory
    assert orders == [None] * len(requests)
