"""Random attacks on the certified bounds: random designs from ``[design.ranges]``, random
``dbar``, random plants from the ``[uncertainty]`` box, every controller.

Each drawn case is certified (:func:`~workbench.worstcase.certify.dispatch.certify_bound`, which
re-checks its own certificate), then attacked with the gradient search, random bang-bang and
uniform signals, perturbations of the worst signal found and resonant sines: a peak above a
certified bound fails the test. A case that gets no bound must say why. The draws are seeded, so
a failure names a reproducible case. Short horizons keep each case a few seconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from workbench.bench.coverage import design_points
from workbench.control.loop import CONTROLLERS, build_closed_loop
from workbench.design.space import apply
from workbench.plant.from_study import plant_for
from workbench.study.model import load_study, with_overrides
from workbench.verify.regions import perturbed
from workbench.worstcase.certify.dispatch import certify_bound
from workbench.worstcase.problem import build_problem
from workbench.worstcase.search.ocp import solve_ocp

pytestmark = pytest.mark.slow

HORIZON = 2.5
CASES = 6
SEED = 20261219


def _cases() -> list[dict[str, Any]]:
    rng = np.random.default_rng(SEED)
    base = with_overrides(load_study(), {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01})
    designs = design_points(base, CASES, seed=SEED % 1000)
    u = base.uncertainty
    out = []
    for i, values in enumerate(designs):
        out.append(
            {
                "id": i,
                "design": values,
                "controller": CONTROLLERS[i % len(CONTROLLERS)]
                if i >= 2
                else ("mrac", "mrac_smc")[i],
                "dbar": float(rng.uniform(0.3, 1.2)),
                "scales": {
                    "omega_scale": float(rng.uniform(*u.omega_scale)),
                    "zeta_scale": float(rng.uniform(*u.zeta_scale)),
                    "kp_scale": float(rng.uniform(*u.kp_scale)),
                },
            }
        )
    return out


def _attack_signals(problem: Any, best: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    n, dbar = problem.n_cells, problem.dbar
    out = [dbar * np.sign(rng.normal(size=n)) for _ in range(4)]
    out += [rng.uniform(-dbar, dbar, size=n) for _ in range(2)]
    for rate in (0.02, 0.1):
        flip = rng.random(n) < rate
        out.append(problem.project(np.where(flip, -best, best) + 0.1 * dbar * rng.normal(size=n)))
    t = problem.cell_times
    for omega in rng.uniform(5.0, 15.0, size=3):  # around the first mode
        out.append(dbar * np.sin(omega * t))
        out.append(dbar * np.sign(np.sin(omega * t)))
    return out


@pytest.mark.parametrize("case", _cases(), ids=lambda c: f"case{c['id']}-{c['controller']}")
def test_no_attack_exceeds_a_certified_bound(case: dict[str, Any]) -> None:
    study = with_overrides(
        load_study(),
        {"worstcase.horizon": HORIZON, "worstcase.grid": 0.01, "worstcase.dbar": case["dbar"]},
    )
    study = apply(study, case["design"])
    s = case["scales"]
    plant = perturbed(plant_for(study, "design"), s["omega_scale"], s["zeta_scale"], s["kp_scale"])
    loop = build_closed_loop(study, controller=case["controller"], plant=plant)
    problem = build_problem(
        study, controller=case["controller"], objective="peak", loop=loop, jit=False
    )
    cert = certify_bound(problem)
    if not cert.certified:
        assert cert.bound is None and cert.reason, "no bound must come with its reason"
        pytest.skip(f"no certified bound for {case}: {cert.reason}")
    assert cert.bound is not None and np.isfinite(cert.bound)
    rng = np.random.default_rng(SEED + case["id"])
    found = solve_ocp(problem, budget=10, starts=1, seed=case["id"])
    signals = [found.best_d, *_attack_signals(problem, found.best_d, rng)]
    peaks = [problem.value(problem.simulate(d)) for d in signals]
    assert max(peaks) <= cert.bound, (case, max(peaks), cert.bound)
    assert found.best_value <= cert.bound
    # every signal respects |d| <= dbar, so the attack is a legal one
    assert all(np.max(np.abs(d)) <= case["dbar"] * (1 + 1e-12) for d in signals)


def test_random_plants_of_the_redesign_box_stay_under_their_leaf_bounds() -> None:
    """The committed box certificate, attacked inside the box: random plants (not only the
    corners and the centre the design searched) stay under the bound of every leaf holding
    them, at the redesign's full horizon."""
    from workbench.design.evaluate import worst_case
    from workbench.design.redesign import load_redesign, result_step
    from workbench.design.robust import _plant

    study = load_study()
    redesign = load_redesign(study)
    box = result_step(study=study).data["robust"]["bound"]
    assert box["certified"] is True
    rng = np.random.default_rng(SEED)
    whole = redesign.uncertainty.model_dump()
    for _ in range(3):
        scales = {axis: float(rng.uniform(*whole[axis])) for axis in box["leaves"][0]["box"]}
        holding = [
            leaf
            for leaf in box["leaves"]
            if all(lo <= scales[a] <= hi for a, (lo, hi) in leaf["box"].items())
        ]
        assert holding, scales  # the leaves cover the box
        found = worst_case(redesign, budget=3, plant=_plant(redesign, scales))["found"]
        assert 0 < found <= min(leaf["bound"] for leaf in holding), (scales, found)
