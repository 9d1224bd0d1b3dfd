"""The adaptive loops' exact model is proven to be the simulated loop: an exact polynomial
identity for the graph, a structural match for the tanh compensator, and a certificate that is
null with the reason as soon as one coefficient of the model differs."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np
import pytest

from workbench.control.loop import build_closed_loop
from workbench.plant.from_study import plant_for
from workbench.plant.model import Plant
from workbench.study.model import load_study, with_overrides
from workbench.worstcase.certify import graph_polynomial as gp
from workbench.worstcase.certify.adaptive import model as model_mod
from workbench.worstcase.certify.adaptive.fidelity import model_matches
from workbench.worstcase.certify.adaptive.model import _parts, build_model
from workbench.worstcase.certify.adaptive.search import adaptive_bound, recheck_adaptive
from workbench.worstcase.certify.certificate import CHECK_FAILED, NOT_APPLICABLE, Failed
from workbench.worstcase.problem import build_problem

HORIZON = 2.5


@pytest.fixture(scope="module")
def study() -> Any:
    return with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})


def test_graph_replay_is_the_hand_expanded_polynomial() -> None:
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    f = ca.Function("f", [x, y], [ca.vertcat((x[0] + 0.1) * (y - x[1]) ** 2 / 4, -x[1], 0)])
    out = gp.graph_polynomials(f, {0: [gp.var(0), gp.var(1)], 1: [gp.var(2)]})[0]
    t = Fraction(0.1)  # the double 0.1, exactly
    q = Fraction(1, 4)
    # (x0 + t)(y^2 - 2 x1 y + x1^2) / 4, variables x0 = 0, x1 = 1, y = 2
    want = {
        (0, 2, 2): q,
        (0, 1, 2): -2 * q,
        (0, 1, 1): q,
        (2, 2): t * q,
        (1, 2): -2 * t * q,
        (1, 1): t * q,
    }
    assert out[0] == want
    assert out[1] == {(1,): Fraction(-1)} and out[2] == {}
    assert not gp.same(out[0], {**want, (2, 2): t * q + Fraction(1, 2**80)})


@pytest.mark.parametrize(
    "expr, op", [(lambda x: ca.tanh(x), "OP_TANH"), (lambda x: 1 / (1 + x), "non-constant")]
)
def test_graph_replay_refuses_what_is_not_a_polynomial(expr: Any, op: str) -> None:
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [expr(x)])
    with pytest.raises(gp.NotPolynomial, match=op):
        gp.graph_polynomials(f, {0: [gp.var(0)]})


@pytest.mark.parametrize("controller", ["mrac", "mrac_smc"])
@pytest.mark.parametrize("plant", ["design", "truth"])
def test_model_is_proven_to_be_the_loop(study: Any, controller: str, plant: str) -> None:
    loop = build_problem(study, controller=controller, plant=plant, jit=False).loop
    assert model_matches(loop) is None


def test_filtered_derivative_loop_is_proven_too(study: Any) -> None:
    s = with_overrides(study, {"smc.derivative": "filtered"})
    assert model_matches(build_problem(s, controller="mrac_smc", jit=False).loop) is None


def test_one_ulp_in_one_coefficient_is_caught(study: Any) -> None:
    """A tolerance of 1e-9 at sample states would pass these; the exact identity does not."""
    loop = build_problem(study, controller="mrac_smc", jit=False).loop
    parts = _parts(loop)
    assert not isinstance(parts, Failed)
    for name, idx in (("A0", (1, 0)), ("Bd", (1,)), ("Cs", (0,)), ("Cw", (0, 2))):
        M = getattr(parts, name).copy()
        assert M[idx] != 0
        M[idx] = M[idx] * (1 + Fraction(1, 2**52))
        got = model_matches(loop, replace(parts, **{name: M}))
        assert isinstance(got, Failed) and got.status == CHECK_FAILED
        assert "not the loop's right-hand side" in got.reason
    setup = {**loop.setup, "controller": {**loop.setup["controller"], "gamma": [9.0, 9, 9, 9]}}
    got = model_matches(replace(loop, setup=setup))
    assert isinstance(got, Failed) and got.status == CHECK_FAILED and "differs" in got.reason
    smc = {**loop.setup["controller"]["smc"], "a": loop.setup["controller"]["smc"]["a"] * 1.5}
    setup = {**loop.setup, "controller": {**loop.setup["controller"], "smc": smc}}
    got = model_matches(replace(loop, setup=setup))  # the tanh law is not the loop's
    assert isinstance(got, Failed) and got.status == NOT_APPLICABLE


def test_user_plant_model_uses_the_loops_product(study: Any, user_plant: Plant) -> None:
    plant = user_plant
    Cp, A = np.asarray(plant.C, float).reshape(1, -1), np.asarray(plant.A, float)
    exact = model_mod.qarray(Cp) @ model_mod.qarray(A)
    rounded = model_mod.qarray(Cp @ A)
    assert np.any(exact != rounded)  # the case this test is about
    s = with_overrides(study, {"smc.derivative": "ideal"})
    for controller in ("mrac", "mrac_smc"):
        loop = build_closed_loop(s, controller=controller, plant=plant)
        assert model_matches(loop) is None
        assert not isinstance(build_model(loop, 0.5), Failed)
    loop = build_closed_loop(s, controller="mrac_smc", plant=plant)
    parts = _parts(loop)
    assert not isinstance(parts, Failed)
    Cs = parts.Cs.copy()
    Cs[: plant.n_states] = exact.ravel() + Fraction(s.smc.lam) * model_mod.qarray(Cp).ravel()
    got = model_matches(loop, replace(parts, Cs=Cs))  # the exact product is not the loop's
    assert isinstance(got, Failed) and "s differs" in got.reason


def test_a_mismatching_model_makes_the_certificate_null(
    study: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    problem = build_problem(study, controller="mrac", objective="peak", jit=False)
    cert = adaptive_bound(problem)
    assert cert.certified and recheck_adaptive(problem, cert).ok
    real = model_mod._parts

    def perturbed(loop: Any) -> Any:
        parts = real(loop)
        A0 = parts.A0.copy()
        A0[1, 0] = A0[1, 0] * (1 + Fraction(1, 2**40))
        return replace(parts, A0=A0)

    monkeypatch.setattr(model_mod, "_parts", perturbed)
    got = recheck_adaptive(problem, cert)
    assert not got.ok and got.status == CHECK_FAILED
    assert "not the loop's right-hand side" in got.reason
    again = adaptive_bound(problem)
    assert again.bound is None and not again.certified
    assert again.reason is not None and "not the loop's right-hand side" in again.reason


def test_plant_family_in_the_design_study_matches(study: Any) -> None:
    loop = build_closed_loop(study, controller="mrac", plant=plant_for(study, "truth"))
    assert model_matches(loop) is None
