"""Certified bounds: never below a reachable value, exact on linear loops, null when unsound,
and rejected by the re-check when tampered with."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from workbench.control.loop import build_closed_loop
from workbench.plant.from_study import plant_for
from workbench.study.model import with_overrides
from workbench.worstcase.certify.certificate import CHECK_FAILED, PASSED, Recheck
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.certify.fixed_smc.small_gain import (
    certify_small_gain,
    recheck_small_gain,
)
from workbench.worstcase.certify.fixed_smc.star_norm import certify_lmi, recheck_lmi
from workbench.worstcase.certify.linear import certify_linear, recheck_linear
from workbench.worstcase.certify.sector import rho_float
from workbench.worstcase.linear import bounds
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.driver import run_method
from workbench.worstcase.validated.l1 import l1_upper

PASSED_CHECK = Recheck(ok=True, status=PASSED)  # and no reason


def smc_problem(study: Any, eta: float, **over: Any) -> Any:
    study = with_overrides(study, over) if over else study
    loop = build_closed_loop(
        study, controller="fixed_smc", plant=plant_for(study, "design"), eta=eta
    )
    return build_problem(study, controller="fixed_smc", loop=loop, jit=False)


@pytest.fixture(scope="module")
def fixed(small_study: Any) -> tuple[Any, Any]:
    problem = build_problem(small_study, controller="fixed", jit=False)
    return problem, certify_bound(problem)


@pytest.fixture(scope="module")
def smc(small_study: Any) -> tuple[Any, Any]:
    problem = smc_problem(small_study, 4.0)
    return problem, certify_bound(problem)


def _signals(problem: Any, best: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    n, dbar = problem.n_cells, problem.dbar
    out = [best, -best]
    out += [dbar * np.sign(rng.normal(size=n)) for _ in range(4)]
    out += [rng.uniform(-dbar, dbar, size=n) for _ in range(2)]
    for scale in (0.02, 0.2):
        out += [problem.project(best + scale * dbar * rng.normal(size=n)) for _ in range(3)]
    flips = best.copy()
    flips[rng.choice(n, size=n // 20, replace=False)] *= -1
    return [*out, flips]


@pytest.mark.parametrize("which", ["fixed", "smc"])
def test_bound_is_never_below_a_reachable_value(which: str, request: Any) -> None:
    problem, cert = request.getfixturevalue(which)
    assert cert.certified and cert.bound is not None
    outcome = run_method(problem, "ocp", budget=20, starts=1, quiet=True)
    assert outcome.best_value <= cert.bound
    rng = np.random.default_rng(7)
    values = [problem.value(problem.simulate(d)) for d in _signals(problem, outcome.best_d, rng)]
    assert max(values) <= cert.bound
    # the search gets close: the bound is not vacuous
    assert outcome.best_value >= (0.999 if which == "fixed" else 0.95) * cert.bound


def test_linear_bound_is_the_exact_l1_norm(fake: Any) -> None:
    case = (6.0, 0.05, 2.0, 0.5, 1.0)
    loop = fake.loop(*case)
    problem = build_problem(
        with_overrides(_study(), {"worstcase.horizon": 3.0}),
        controller="fixed",
        loop=loop,
        simulator=fake.rk4,
    )
    cert = certify_linear(problem)
    exact = fake.l1(*case, T=3.0)
    assert cert.certified and cert.bound is not None
    assert exact <= cert.bound * (1 + 1e-13) and cert.bound == pytest.approx(exact, rel=1e-12)


def _study() -> Any:
    from workbench.study.model import load_study

    return load_study()


def test_every_method_agrees_on_a_linear_loop(small_study: Any, fixed: tuple[Any, Any]) -> None:
    """With eta = 0 the fixed_smc loop is the fixed loop: small gain = l1, the LMI above it."""
    problem, linear = fixed
    zero = smc_problem(small_study, 0.0)
    lin = bounds.linearise(problem.loop)
    assert lin is not None
    exact = bounds.l1_continuous(lin, horizon=problem.horizon)
    sg = certify_small_gain(zero)
    assert linear.bound == pytest.approx(exact, rel=1e-9)
    assert sg.certified and sg.bound == pytest.approx(exact, rel=1e-9)
    lmi = certify_lmi(zero)
    assert lmi.certified and lmi.bound is not None and lmi.bound >= exact


def test_fixed_smc_uses_the_tightest_method(smc: tuple[Any, Any]) -> None:
    _, cert = smc
    values = [v for v in cert.candidates.values() if v is not None]
    assert set(cert.candidates) == {"small-gain", "star-norm-lmi"}
    assert cert.bound == min(values) and cert.method == "small-gain"
    assert "fixed_point_iterates" in cert.arrays and "star-norm-lmi.P" in cert.arrays


def test_rho_is_the_maximum_of_the_remainder() -> None:
    eta, a = 4.0, 0.5
    for c in (0.0, 0.3, 0.9, 1.0):
        for S in (0.5, 3.0, 20.0):
            s = np.linspace(-S, S, 200001)
            brute = np.max(np.abs(c * eta * a * s - eta * np.tanh(a * s)))
            assert rho_float(S, c, eta, a) == pytest.approx(brute, rel=1e-8)


def test_assumptions_violated_give_null_with_reason(small_study: Any, fake: Any) -> None:
    # an unstable frozen loop: the ellipsoid method needs stability
    unstable = smc_problem(small_study, 0.5, **{"mrac.theta0": [4.0, 2.0, -5.0, -2.0]})
    lmi = certify_lmi(unstable)
    assert lmi.bound is None and "not stable" in (lmi.reason or "")
    # a loop that is not affine (adaptive gain) passed off as a linear one
    nonlinear = fake.loop(adaptive=True)
    problem = build_problem(small_study, controller="fixed", loop=nonlinear, simulator=fake.rk4)
    cert = certify_linear(problem)
    assert cert.bound is None and "not affine" in (cert.reason or "")
    # a loop that does not start at rest
    moved = replace(fake.loop(), x0=np.array([0.1, 0.0, 1.0]))
    cert = certify_linear(
        build_problem(small_study, controller="fixed", loop=moved, simulator=fake.rk4)
    )
    assert cert.bound is None and "not at rest" in (cert.reason or "")
    # a compensator channel that is not what the loop simulates (here: the loop without SMC)
    good = smc_problem(small_study, 0.5)
    plain = build_closed_loop(small_study, controller="fixed", plant=good.loop.plant)
    wrong = replace(good, loop=replace(good.loop, rhs=plain.rhs))
    cert = certify_small_gain(wrong)
    assert cert.bound is None and "not its linear part closed" in (cert.reason or "")
    # objectives without a certified argument
    energy = build_problem(small_study, controller="fixed", objective="energy", jit=False)
    cert = certify_bound(energy)
    assert cert.bound is None and "energy" in (cert.reason or "")


def test_recheck_rejects_tampered_linear_certificate(fixed: tuple[Any, Any]) -> None:
    problem, cert = fixed
    assert recheck_linear(cert, problem) == PASSED_CHECK
    low = replace(cert, details={**cert.details, "l1": {"yd": cert.details["l1"]["yd"] * 0.999}})
    assert not recheck_linear(low, problem).ok
    A = cert.arrays["A"].copy()
    A[0, 1] *= 1.001
    assert not recheck_linear(replace(cert, arrays={**cert.arrays, "A": A}), problem).ok
    assert not recheck_linear(replace(cert, bound=cert.bound * 0.999), problem).ok


def test_recheck_rejects_tampered_smc_certificates(smc: tuple[Any, Any]) -> None:
    problem, cert = smc
    sg = replace(cert, arrays={k: v for k, v in cert.arrays.items() if "." not in k})
    assert recheck_small_gain(sg, problem) == PASSED_CHECK
    claims = dict(cert.details["l1"])
    claims["sr"] *= 0.99
    got = recheck_small_gain(replace(sg, details={**sg.details, "l1": claims}), problem)
    assert not got.ok and got.status == CHECK_FAILED
    assert "below its validated bound" in (got.reason or "")
    S_low = {**sg.details, "S_bar": 0.5 * sg.details["S_bar"]}
    assert not recheck_small_gain(replace(sg, details=S_low), problem).ok
    lmi = certify_lmi(problem)
    assert lmi.certified and recheck_lmi(lmi, problem) == PASSED_CHECK
    P = lmi.arrays["P"].copy()
    P[0, 0] *= 0.5
    assert not recheck_lmi(replace(lmi, arrays={**lmi.arrays, "P": P}), problem).ok
    low = {**lmi.details, "gamma2": 0.5 * lmi.details["gamma2"]}
    assert not recheck_lmi(replace(lmi, details=low), problem).ok


def test_channel_norms_match_the_transformed_loop(smc: tuple[Any, Any]) -> None:
    """The stored claims are the validated norms of A - c eta a b_v c_s (recomputed here)."""
    problem, cert = smc
    A, B, C = cert.arrays["A"], cert.arrays["B"], cert.arrays["C"]
    k = cert.details["c"] * cert.details["eta"] * cert.details["a"]
    Ac = A - k * B[:, [1]] @ C[[1], :]
    yd = l1_upper(Ac, B[:, 0], C[0], horizon=problem.horizon)
    assert yd.upper == pytest.approx(cert.details["l1"]["yd"], rel=1e-12)


def test_certified_region_scales_and_keeps_the_bound(
    fixed: tuple[Any, Any], smc: tuple[Any, Any]
) -> None:
    from workbench.pipeline.brackets import REGION_DBARS, certified_region

    problem, cert = fixed
    region = certified_region(problem, cert)
    assert region == pytest.approx([d * cert.bound for d in REGION_DBARS], rel=1e-15)
    problem, cert = smc
    region = certified_region(problem, cert)
    assert all(v is not None for v in region)
    assert region[REGION_DBARS.index(1.0)] == pytest.approx(cert.bound, rel=1e-12)
    assert all(a < b for a, b in zip(region[:-1], region[1:], strict=True))
    # a certified point is above what a search reaches at that dbar
    big = problem.with_dbar(4.0)
    found = run_method(big, "ocp", budget=6, starts=1, quiet=True).best_value
    assert found <= region[-1]


@pytest.mark.parametrize("which", ["fixed", "smc"])
def test_a_bound_for_all_t_covers_the_horizon_bound_and_a_long_search(
    which: str, request: Any, small_study: Any
) -> None:
    """sup over t >= 0 is at least sup over [0, T], and above peaks found on a 4 T horizon."""
    problem, cert = request.getfixturevalue(which)
    forever = certify_bound(problem, for_all_t=True)
    assert forever.certified and forever.bound is not None and cert.bound is not None
    assert forever.bound >= cert.bound * (1 - 1e-12)
    if forever.method != "star-norm":
        assert forever.details["for_all_t"] is True and forever.details["horizon_s"] is None
    longer = build_problem(
        small_study,
        controller=problem.controller,
        loop=problem.loop,
        horizon=4 * problem.horizon,
        jit=False,
    )
    found = run_method(longer, "ocp", budget=6, starts=1, quiet=True).best_value
    assert found <= forever.bound


def test_the_adaptive_loops_are_finite_horizon_only(small_study: Any) -> None:
    problem = build_problem(small_study, controller="mrac", objective="peak")
    forever = certify_bound(problem, for_all_t=True)
    assert forever.bound is None and not forever.certified
    assert forever.reason is not None and forever.reason.startswith("finite horizon only")


def test_the_sector_factor_makes_the_split_exact() -> None:
    """rho is taken for g s - eta tanh(a s) with g the very float the transformed loop uses."""
    from fractions import Fraction

    from workbench.worstcase.certify.fixed_smc.small_gain import sector_c

    for c, eta, a in ((0.7, 0.5, 0.5), (0.9, 4.0, 3.7), (1 / 3, 3.873, 3.588), (1.0, 0.1, 7.0)):
        g = c * (eta * a)  # as transformed() computes it
        exact = sector_c(c, eta, a)
        assert exact * Fraction(eta) * Fraction(a) == Fraction(g)
        assert abs(float(exact) - c) <= 4e-16 * c
