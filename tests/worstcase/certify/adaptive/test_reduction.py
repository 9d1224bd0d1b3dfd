"""The adaptive model is restricted to its exact reachable subspace: the reduction is checked
against a textbook case and a simulation, and the reduced model of every paper-study loop has
the same input-output map as the full one (equal Markov parameters, in exact arithmetic)."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.study.model import load_study
from workbench.worstcase.certify.adaptive import model as model_mod
from workbench.worstcase.certify.adaptive.model import build_model
from workbench.worstcase.certify.adaptive.reduction import reachable_subspace
from workbench.worstcase.problem import build_problem


def q(rows: list[list[Any]]) -> np.ndarray:
    return np.array([[Fraction(v) for v in row] for row in rows], dtype=object)


def test_a_fully_reachable_pair_is_not_reduced() -> None:
    A = q([[0, 1], [-2, -3]])
    assert reachable_subspace(A, q([[0], [1]])) is None


def test_two_filters_of_one_input_span_one_direction() -> None:
    # x1' = -x1 + u, x2' = -x2 + 2u: from rest x2 = 2 x1 for every input
    A, B = q([[-1, 0], [0, -1]]), q([[1], [2]])
    got = reachable_subspace(A, B)
    assert got is not None
    pivots, V = got
    assert pivots == (0,)
    assert V.tolist() == [[Fraction(1)], [Fraction(2)]]
    # the identity along a simulated solution under an arbitrary input (independent of the
    # algebra above)
    Af, Bf = np.array(A, float), np.array(B, float).ravel()
    sol = solve_ivp(
        lambda t, x: Af @ x + Bf * np.sin(3 * t) * np.exp(-0.1 * t),
        (0.0, 5.0),
        [0.0, 0.0],
        rtol=1e-11,
        atol=1e-13,
        dense_output=True,
    )
    x = sol.sol(np.linspace(0, 5, 50))
    assert np.max(np.abs(x[1] - 2 * x[0])) <= 1e-10


def test_an_uncontrollable_mode_is_dropped() -> None:
    # the second state is driven by nothing that B or the first state reach
    A, B = q([[-1, 0], [1, -2]]), q([[1], [0]])
    # x2' = x1 - 2 x2 is reached through x1: nothing to drop
    assert reachable_subspace(A, B) is None
    A2 = q([[-1, 1], [0, -2]])
    pivots, V = reachable_subspace(A2, B)  # type: ignore[misc]
    assert pivots == (0,) and V.tolist() == [[Fraction(1)], [Fraction(0)]]


def markov(A: np.ndarray, B: np.ndarray, C: np.ndarray, k: int) -> list[Any]:
    out, v = [], B
    for _ in range(k):
        out.append(C @ v)
        v = A @ v
    return out


@pytest.mark.parametrize(
    "controller, plant, c",
    [("mrac", "design", 0), ("mrac_smc", "design", Fraction(9, 10)), ("mrac", "truth", 0)],
)
def test_the_reduced_model_has_the_full_models_input_output_map(
    controller: str, plant: str, c: Fraction, monkeypatch: pytest.MonkeyPatch
) -> None:
    study = load_study()
    loop = build_problem(study, controller=controller, objective="peak", plant=plant).loop
    reduced = build_model(loop, c)
    monkeypatch.setattr(model_mod, "REDUCE", False)
    full = build_model(loop, c)
    assert not isinstance(reduced, model_mod.Failed) and not isinstance(full, model_mod.Failed)
    # 2 of the states are exact combinations of the others on the paper study's loops
    assert reduced.n == full.n - 2
    assert set(reduced.states) < set(full.states)
    assert reduced.outputs.keys() == full.outputs.keys() and reduced.active == full.active
    for name in full.outputs:
        (Cr, Dr), (Cf, Df) = reduced.outputs[name], full.outputs[name]
        assert list(Dr) == list(Df)
        # equal Markov parameters C A^k B up to k = 2n - 1: the same transfer function
        # (state scalings cancel in C A^k B); exact rationals, compared for equality
        k = 2 * full.n
        got, want = markov(reduced.A, reduced.B, Cr, k), markov(full.A, full.B, Cf, k)
        for mr, mf in zip(got, want, strict=True):
            assert list(mr) == list(mf)
