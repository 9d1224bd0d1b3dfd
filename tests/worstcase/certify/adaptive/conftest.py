"""The attack signals both adaptive certificates' tests throw at a bound, the storage models
the dissipation and balancing tests solve on, and a user's two-mode plant."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest


def _signals(problem: Any, best: np.ndarray, seed: int = 0) -> list[np.ndarray]:
    """Random bang-bang and uniform signals, perturbations of *best*, resonant sines/squares."""
    rng = np.random.default_rng(seed)
    n, dbar = problem.n_cells, problem.dbar
    out = [dbar * np.sign(rng.normal(size=n)) for _ in range(3)]
    out += [rng.uniform(-dbar, dbar, size=n) for _ in range(2)]
    for _ in range(3):
        flip = rng.random(n) < 0.05
        out.append(problem.project(np.where(flip, -best, best) + 0.1 * dbar * rng.normal(size=n)))
    t = problem.cell_times
    for omega in (8.6, 8.9, 9.2):  # the frozen loop's resonance is near 8.92 rad/s
        out.append(dbar * np.sin(omega * t))
        out.append(dbar * np.sign(np.sin(omega * t)))
    return out


@pytest.fixture(scope="session")
def attack_signals() -> Callable[..., list[np.ndarray]]:
    """:func:`_signals`, for tests (conftest is not importable under importlib mode)."""
    return _signals


#: Horizon of :func:`storage_model` (s).
STORAGE_HORIZON = 2.5


@pytest.fixture(scope="module")
def storage_model() -> tuple[Any, np.ndarray, float]:
    """The paper study's ``mrac_smc`` at c = 0.9 over 2.5 s: its adaptive model, Lyapunov
    weight and horizon, what the storage LMIs of the dissipation tests are built on."""
    from fractions import Fraction

    from workbench.study.model import load_study, with_overrides
    from workbench.worstcase.certify.adaptive import dissipation as ds
    from workbench.worstcase.certify.adaptive.model import build_model
    from workbench.worstcase.problem import build_problem

    overrides = {"worstcase.horizon": STORAGE_HORIZON, "worstcase.grid": 0.01}
    study = with_overrides(load_study(), overrides)
    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    model = build_model(problem.loop, Fraction(9, 10))
    PL, _ = ds.lyapunov_weight(model.Af)
    return model, PL, STORAGE_HORIZON


@pytest.fixture(scope="session")
def user_plant() -> Any:
    """A two-mode plant built with python-control (modes at 8 and 30 rad/s, damping 0.01), in a
    non-modal realisation (so that the float product C_p A_p is not the exact one); built as
    ``workbench bench --only certified_plants`` builds its plants."""
    from workbench.bench.plants import plant_from

    T = [[1.0, 0.1, 0.0, 0.3], [0.0, 1.0, 0.0, 0.0], [0.2, 0.0, 1.0, 0.1], [0, 0, 0, 1]]
    return plant_from({"w": [8.0, 30.0], "zeta": [0.01, 0.01], "T": T})


def _mrac_storage(plant: Any) -> tuple[Any, np.ndarray]:
    """mrac of the paper study on *plant* over its 20 s: the adaptive model and its Lyapunov
    weight, what the storage LMIs of the dissipation and balancing tests are solved on."""
    from workbench.control.loop import build_closed_loop
    from workbench.study.model import load_study
    from workbench.worstcase.certify.adaptive import dissipation as ds
    from workbench.worstcase.certify.adaptive.model import build_model

    model = build_model(build_closed_loop(load_study(), controller="mrac", plant=plant))
    PL, _ = ds.lyapunov_weight(model.Af)
    return model, PL


@pytest.fixture(scope="session")
def mrac_storage() -> Callable[[Any], tuple[Any, np.ndarray]]:
    """:func:`_mrac_storage`, for tests (conftest is not importable under importlib mode)."""
    return _mrac_storage


def _user_plant_is_certified(attack_signals: Any, user_plant: Any, controller: str) -> None:
    """The study's 20 s at dbar 1: the plant's storage LMIs are answered with float violations
    of 1e-10 to 5e-9 that the exact check refuses; refused by the screen and solved again at a
    larger margin, mrac is certified (measured 0.3211157 against a found 0.3027115,
    0.3216115 once the balanced attempts solve more of the search's LMIs, now 0.3216175 once
    the memory's start gives way; null while such answers passed the screen) and so is
    mrac_smc (0.2383798, 0.2383840, now 0.2383874, against 0.2219597; 0.2557965 then); each
    certificate re-checks and no attack exceeds it: the search, its best signal and its
    negative, random, perturbed and periodic signals."""
    from workbench.control.loop import build_closed_loop
    from workbench.study.model import load_study
    from workbench.worstcase.certify.adaptive.windowed.argument import METHOD
    from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
    from workbench.worstcase.certify.dispatch import certify_bound
    from workbench.worstcase.problem import build_problem
    from workbench.worstcase.search.ocp import solve_ocp

    study = load_study()
    loop = build_closed_loop(study, controller=controller, plant=user_plant)
    problem = build_problem(study, controller=controller, objective="peak", loop=loop)
    cert = certify_bound(problem)
    assert cert.certified and cert.bound is not None, cert.reason
    assert cert.method == METHOD
    assert recheck_windowed(problem, cert).ok
    found = solve_ocp(problem, budget=12, starts=1, seed=7)
    best = found.best_d
    attack = [best, -best, *attack_signals(problem, best, 7)]
    worst = max(found.best_value, *(problem.value(problem.simulate(d)) for d in attack))
    assert 0.85 * cert.bound <= worst <= cert.bound  # measured found/bound 0.941 and 0.931


@pytest.fixture(scope="session")
def user_plant_is_certified() -> Callable[..., None]:
    """:func:`_user_plant_is_certified`, for the two files that run it (one loop each, so that
    the slow run's two workers take one each)."""
    return _user_plant_is_certified
