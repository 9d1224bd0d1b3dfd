"""Continuation in dbar: the walk from a smaller dbar that closes (the search stood in for), and
on a real loop, a certificate where the cold windowed search diverges: re-checked, above every
signal the search and its perturbations reach."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify.adaptive.windowed import continuation
from workbench.worstcase.certify.adaptive.windowed import search as windowed_search
from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
from workbench.worstcase.certify.adaptive.windowed.search import windowed_bound
from workbench.worstcase.certify.certificate import DIVERGES
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp


class _Problem(SimpleNamespace):
    def with_dbar(self, dbar: float) -> _Problem:
        return _Problem(dbar=dbar)


def _stand_in(
    monkeypatch: pytest.MonkeyPatch, reach: Any, ahead: bool = False
) -> list[tuple[float, Any]]:
    """The float search stood in for: it closes at ``dbar`` iff ``dbar <= reach(centre)`` (or
    ``reach(centre, windows)`` where it takes two arguments), and its claim proves the range
    ``[dbar, dbar]`` of theta(T) - theta(0), so the next centre is ``theta(0) + dbar``
    (theta(0) = 0). Returns the list of ``(dbar, centre)`` searched (``windows`` too, where
    *reach* takes it). *ahead*: whether a diverging step is tried again at the centre moved
    ahead (off unless asked for, so that the other tests count the searches without it)."""
    calls: list[tuple[float, Any]] = []
    both = reach.__code__.co_argcount == 2

    def search(
        problem: Any,
        c: float,
        count: int,
        centre: Any = None,
        above: Any = None,
        seed: Any = None,
        plain: bool = True,
    ) -> Any:
        at = None if centre is None else float(centre[0])
        calls.append((problem.dbar, at, count) if both else (problem.dbar, at))
        if problem.dbar > (reach(at, count) if both else reach(at)):
            return windowed_search.WindowFailed(DIVERGES, "diverges", window=count - 1)
        model = SimpleNamespace(theta0=np.zeros(1), active=(0,), centre=None)
        w = SimpleNamespace(model=model, constraint=None)
        claim = [[problem.dbar, 0.0, 0.0]]  # (delta, S, Psi): what scales into the next seed
        return (w, claim, {"Y": [problem.dbar], "range": [(problem.dbar, problem.dbar)]})

    monkeypatch.setattr(windowed_search, "claim_at", search)
    monkeypatch.setattr(windowed_search, "CONSTRAIN", False)  # stand-in claims
    monkeypatch.setattr(windowed_search, "_recentred", lambda *_a, **_k: [])
    monkeypatch.setattr(continuation, "AHEAD", ahead)
    return calls


def _continued(*args: Any) -> Any:
    """:func:`continuation.continued` with the search functions stood in for by
    :func:`_stand_in` (as the windowed search passes its own)."""
    return continuation.continued(
        *args, search=windowed_search.claim_at, recentre=windowed_search._recentred
    )


def test_the_walk_starts_where_the_cold_search_closes_and_carries_the_centre(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls = _stand_in(monkeypatch, lambda centre: 2.0 if centre is None else centre + 0.3)
    scan: list[dict[str, Any]] = []
    claims, details = _continued(_Problem(dbar=2.5), 0.0, 16, scan, [])
    # the start: 0.8 * 2.5 = 2; steps of at most 10 % of 2.5, each at the last claim's centre
    assert calls == [(2.0, None), (2.25, 2.0), (2.5, 2.25)]
    assert details == {"from_dbar": 2.0, "dbars": [2.0, 2.25, 2.5], "c": 0.0, "windows": 16}
    assert [peak for peak, _ in claims] == [2.5]  # only the claim at the target is a candidate
    assert [e["dbar"] for e in scan] == [2.0, 2.25, 2.5] and all(e["continuation"] for e in scan)


def test_a_diverging_step_is_halved_and_the_walk_stops_after_the_last_halving(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _stand_in(monkeypatch, lambda centre: 2.0 if centre is None else centre + 0.1)
    claims, details = _continued(_Problem(dbar=2.5), 0.0, 16, [], [])
    assert details is not None and details["dbars"][-1] == 2.5
    assert np.all(np.diff(details["dbars"]) <= 0.1 + 1e-12)  # halved to 0.0625, then walked on
    assert claims and claims[0][0] == 2.5
    # a wall at 2.3: the start closes at 2, the walk halves its step twice and gives up
    calls = _stand_in(monkeypatch, lambda centre: 2.0 if centre is None else min(centre + 0.3, 2.3))
    reasons: list[str] = []
    claims, details = _continued(_Problem(dbar=2.5), 0.5, 16, [], reasons)
    assert claims == [] and details is None
    assert "carried from dbar 2 to 2.25" in reasons[0] and "at 2.312" in reasons[0]
    # stopped at 2.25, 90 % of the way: one search at 2.5 on twice the windows, which diverges
    assert [d for d, _ in calls] == [2.0, 2.25, 2.5, 2.375, 2.3125, 2.5]
    assert "at 2.5 on 32 windows: diverges" in reasons[0]
    # where the finer cut closes, its claim at 2.5 is the candidate
    calls = _stand_in(
        monkeypatch,
        lambda centre, windows: (
            2.0 if centre is None else (centre + 0.3 if windows == 32 else min(centre + 0.3, 2.3))
        ),
    )
    claims, details = _continued(_Problem(dbar=2.5), 0.5, 16, [], [])
    assert calls[-1] == (2.5, 2.25, 32) and [peak for peak, _ in claims] == [2.5]
    assert details == {"from_dbar": 2.0, "dbars": [2.0, 2.25, 2.5], "c": 0.5, "windows": 32}
    # stopped short of 90 %: no finer search
    calls = _stand_in(
        monkeypatch, lambda centre, windows: 2.0 if centre is None else min(centre + 0.3, 2.2)
    )
    assert _continued(_Problem(dbar=2.5), 0.5, 16, [], []) == ([], None)
    assert calls and all(w == 16 for _, _, w in calls)
    # no start: the cold search closes nowhere below
    _stand_in(monkeypatch, lambda centre: 0.1)
    reasons = []
    assert _continued(_Problem(dbar=2.5), 0.0, 16, [], reasons) == ([], None)
    assert "closes at none of dbar * 0.8^1..4" in reasons[0]


def test_a_diverging_step_is_tried_again_at_the_centre_moved_ahead(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The stand-in closes only at a centre at least dbar - 0.01 (theta(0) = 0): the last
    claim's centre (the last dbar) lags, the one moved ahead by (next / last)^2 does not."""
    calls = _stand_in(
        monkeypatch, lambda centre: 2.0 if centre is None else (9.0 if centre >= 2.24 else 0.0),
        ahead=True,
    )  # fmt: skip
    claims, details = _continued(_Problem(dbar=2.5), 0.0, 16, [], [])
    assert details is not None and details["dbars"] == [2.0, 2.25, 2.5]
    # each step: at the lagging centre (diverges), then ahead: 2 * (2.25 / 2)^2 = 2.53125
    assert calls[1:3] == [(2.25, 2.0), (2.25, pytest.approx(2.53125))]
    assert claims and claims[0][0] == 2.5


def test_a_seed_is_the_claim_scaled_up_and_measured_from_the_new_centre() -> None:
    """Excursions grow like dbar^2, s like dbar, psi like dbar^3 (each with its room), and an
    excursion bound measured from a centre moved by c is larger by |c| (triangle inequality)."""
    model = SimpleNamespace(theta0=np.array([1.0, 5.0]), active=(0,), centre=np.array([0.5, 5.0]))
    got = (SimpleNamespace(model=model), [[0.1, 2.0, 0.3], [0.2, 2.5, 0.4]], {})
    seed = continuation.seed_for(got, 2.0, np.array([0.2, 5.0]))
    room_d, room_s, room_psi = continuation.SEED_ROOM
    assert seed[1][0] == pytest.approx(0.2 * 4 * room_d + 0.3, rel=1e-15)
    assert seed[0][1] == pytest.approx(2.0 * 2 * room_s, rel=1e-15)
    assert seed[1][2] == pytest.approx(0.4 * 8 * room_psi, rel=1e-15)


@pytest.fixture(scope="module")
def carried() -> tuple[Any, Any]:
    """mrac on the paper study at 2.5 s horizon and a dbar where the cold windowed search
    (4 windows) diverges: certified by the continuation."""
    study = with_overrides(load_study(), {"worstcase.horizon": 2.5, "worstcase.grid": 0.01})
    problem = build_problem(study, controller="mrac", objective="peak", dbar=DBAR, jit=False)
    return problem, windowed_bound(problem, windows=(4,), descend=True)


DBAR = 20.0


def test_a_dbar_the_cold_search_cannot_reach_is_certified_by_continuation(
    carried: tuple[Any, Any], attack_signals: Any
) -> None:
    problem, cert = carried
    cold = [e for e in cert.details["scan"] if not e.get("continuation")]
    assert cold and all(e["peak"] is None for e in cold)  # the cold search closed nowhere
    assert cert.certified and cert.details["continuation"]["dbars"][-1] == DBAR
    assert cert.details["continuation"]["from_dbar"] < DBAR and "centre" in cert.details
    # the re-check alone (a second, exact computation) proves it again
    again = recheck_windowed(problem, cert)
    assert again.ok and again.bound == pytest.approx(cert.bound, rel=1e-12)
    # above every signal the search and the perturbations of its best reach
    found = solve_ocp(problem, budget=12, starts=1, seed=3)
    worst = max(found.best_value, *(problem.value(problem.simulate(d)) for d in attack_signals(
        problem, found.best_d, seed=3)))  # fmt: skip
    assert worst <= cert.bound
    assert worst >= 0.5 * cert.bound  # and it is not vacuous
