"""A user's own plant: the two-mode plant of the adaptive tests' conftest (modes at 8 and 30
rad/s, a non-modal python-control realisation), certified end to end as ``workbench
worstcase`` certifies it, re-checked and attacked."""

from __future__ import annotations

from typing import Any

import pytest

from workbench.control.loop import build_closed_loop
from workbench.study.model import load_study
from workbench.worstcase.certify.adaptive.windowed.argument import METHOD
from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mrac", "mrac_smc"])
def test_a_users_two_mode_plant_is_certified_and_above_every_attack(
    attack_signals: Any, user_plant: Any, controller: str
) -> None:
    """The study's 20 s at dbar 1: the plant's storage LMIs are answered with float violations
    of 1e-10 to 5e-9 that the exact check refuses; refused by the screen and solved again at a
    larger margin, mrac is certified (measured 0.3211157 against a found 0.3027115, and
    0.3216115 once the balanced attempts solve more of the search's LMIs; null while such
    answers passed the screen) and so is mrac_smc (0.2383798, now 0.2383840, against
    0.2219597; 0.2557965 then); each certificate re-checks and no attack exceeds it: the
    search, its best signal and its negative, random, perturbed and periodic signals."""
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
