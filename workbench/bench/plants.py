"""``workbench bench --only certified_plants``: the adaptive certificates on plants a user brings.

Seeded random two-mode plants (:func:`two_mode_plant`: modes drawn in 6-10 and 25-35 rad/s,
damping 0.005-0.02, in a random non-modal realisation, the way a user builds a plant with
python-control and passes it to :meth:`~workbench.plant.model.Plant.from_statespace`), each
closed by the study's mrac and mrac_smc at dbar 1 over the study's horizon. For each plant and
controller the worst case is searched (:func:`~workbench.worstcase.search.ocp.solve_ocp`, a
lower bound on the worst peak) and certified
(:func:`~workbench.worstcase.certify.dispatch.certify_bound`, what ``workbench worstcase``
certifies). The points run through :func:`workbench.runtime.executors.run_tasks`, on local
processes or a Dask scheduler.

Reported per controller (the summary of :func:`workbench.bench.coverage.summarise`): the
certified fraction, found/bound (median and worst over the certified points), the median
seconds per certificate and, for every plant that got no bound, its parameters and the reason.
There is no peer tool that certifies these loops, so ``ratio`` is the certified fraction over
all points. Where the paper study's certificates are unchanged by a change to the solvers or the
search, this benchmark shows what the change does to other plants (the float screen of the
storage LMIs that let unproven answers through had left mrac on such plants without a bound).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from workbench.bench.coverage import point_record, run_points, summarise
from workbench.plant.model import Plant
from workbench.study.model import Study, load_study, with_overrides

__all__ = [
    "CONTROLLERS",
    "DBAR",
    "PLANTS",
    "SEED",
    "certified_plants",
    "plant_from",
    "plant_parameters",
    "plant_task",
    "two_mode_plant",
]

PLANTS = 6
SEED = 7
DBAR = 1.0
CONTROLLERS = ("mrac", "mrac_smc")
#: Simulations of each point's worst-case search (one start): a lower bound, not the target.
SEARCH_BUDGET = 12


def two_mode_plant(rng: np.random.Generator) -> dict[str, Any]:
    """The parameters of one random two-mode plant: natural frequencies ``w`` (rad/s), damping
    ratios ``zeta`` and the realisation ``T`` (the identity plus a sparse perturbation); the
    input gains (-0.3, 0.2) and output gains (-2, 0.7) of the modes are fixed."""
    w = [float(rng.uniform(6.0, 10.0)), float(rng.uniform(25.0, 35.0))]
    zeta = [float(z) for z in rng.uniform(0.005, 0.02, 2)]
    T = np.eye(4) + rng.uniform(-0.3, 0.3, (4, 4)) * (rng.random((4, 4)) < 0.4)
    return {"w": w, "zeta": zeta, "T": T.tolist()}


def plant_from(params: dict[str, Any]) -> Plant:
    """The plant of :func:`two_mode_plant`'s *params*, built with python-control."""
    import control

    (w1, w2), (z1, z2) = params["w"], params["zeta"]
    modal = control.ss(
        [
            [0, 1, 0, 0],
            [-(w1**2), -2 * z1 * w1, 0, 0],
            [0, 0, 0, 1],
            [0, 0, -(w2**2), -2 * z2 * w2],
        ],
        [[0], [-0.3], [0], [0.2]],
        [[-2, 0, 0.7, 0]],
        [[0]],
    )
    sys = control.similarity_transform(modal, np.asarray(params["T"], float))
    return Plant.from_statespace(sys, name="design")


def plant_parameters(plants: int, seed: int) -> list[dict[str, Any]]:
    """*plants* seeded draws of :func:`two_mode_plant`."""
    rng = np.random.default_rng(seed)
    return [two_mode_plant(rng) for _ in range(plants)]


def plant_task(task: tuple[Study, str, dict[str, Any]]) -> dict[str, Any]:
    """Picklable unit: search and certify one controller on one plant; times kept apart."""
    from workbench.control.loop import build_closed_loop
    from workbench.worstcase.certify.dispatch import certify_bound
    from workbench.worstcase.problem import build_problem
    from workbench.worstcase.search.ocp import solve_ocp

    study, controller, params = task
    loop = build_closed_loop(study, controller=controller, plant=plant_from(params))
    problem = build_problem(study, controller=controller, objective="peak", loop=loop)
    t0 = time.perf_counter()
    found = solve_ocp(problem, budget=SEARCH_BUDGET, starts=1, seed=0).best_value
    t1 = time.perf_counter()
    cert = certify_bound(problem)
    t2 = time.perf_counter()
    return {
        "controller": controller,
        "parameters": params,
        **point_record(float(found), cert, t1 - t0, t2 - t1),
    }


def certified_plants(
    *,
    plants: int = PLANTS,
    seed: int = SEED,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    study: Study | None = None,
) -> dict[str, Any]:
    """The user-plant benchmark (module docstring); ``points`` lists every record."""
    base = with_overrides(study or load_study(), {"worstcase.dbar": DBAR})
    params = plant_parameters(plants, seed)
    tasks = [(base, controller, p) for p in params for controller in CONTROLLERS]
    records, wall, interrupted = run_points(
        plant_task,
        tasks,
        label="certified_plants",
        executor=executor,
        scheduler=scheduler,
        workers=workers,
    )
    done = [r for r in records if r is not None]
    per = {
        controller: summarise(
            [r for r, (_, c, _) in zip(records, tasks, strict=True) if c == controller]
        )
        for controller in CONTROLLERS
    }
    fraction = sum(r["certified"] for r in done) / len(tasks) if tasks else 0.0
    return {
        "workbench_s": wall,
        "peer": "target: every plant certified (no peer tool)",
        "peer_s": None,
        "ratio": fraction,
        "plants": plants,
        "dbar": DBAR,
        "seed": seed,
        "interrupted": interrupted,
        "certified_fraction": fraction,
        "controllers": per,
        "points": records,
    }
