r"""Robustness of a design over the study's plant-uncertainty box.

The box (``[uncertainty]``) scales the design plant's first mode: natural frequency
:math:`\omega`, damping :math:`\zeta` and high-frequency gain :math:`k_p`
(:func:`workbench.verify.regions.perturbed`).

Two arguments, reported separately:

``kyp``
    The strict KYP condition of the relative-degree-2 proof is about
    :math:`W_m(s)(s + p_0)` alone. For every plant of the box the matching conditions hold
    (one mode: :math:`k_p/(s^2 + 2\zeta\omega s + \omega^2)` has relative degree 2, no zeros,
    and :math:`k_p > 0` because the box's ``kp_scale`` is positive, so the sign of
    :math:`\rho^*` is known), and the plant's own error model :math:`(A_c, B_1, C_c)` realises
    exactly :math:`W_m(s)(s + p_0)`. So the margin proven over the rationals for that transfer
    function holds for every plant of the box: a sound argument for the whole continuum, not
    for sampled plants. The identity of the transfer functions is checked at the box's corners
    (:func:`workbench.verify.context.tf_error`) as a guard on the implementation.
``bound``
    The worst-case peak of ``mrac_smc`` at each corner and the centre of the box: the peak the
    search finds, and the certified bound. A bound at sampled plants does not cover the box;
    the bound part is certified only with a sound covering argument, and none is implemented
    here (a Lipschitz or monotonicity argument in the plant parameters would be needed), so it
    is reported as not certified, with the reason. ``worst_plant`` is the plant whose found
    peak is largest.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

from workbench.design.evaluate import worst_case
from workbench.design.margin import design_margin
from workbench.executors import run_tasks
from workbench.study import Study

TF_TOL = 1e-8


def box_points(study: Study) -> list[dict[str, float]]:
    """The corners of the box and its centre, as scale factors ``{omega, zeta, kp}``."""
    u = study.uncertainty
    corners = [
        {"omega_scale": w, "zeta_scale": z, "kp_scale": k}
        for w, z, k in itertools.product(u.omega_scale, u.zeta_scale, u.kp_scale)
    ]
    centre = {
        "omega_scale": sum(u.omega_scale) / 2,
        "zeta_scale": sum(u.zeta_scale) / 2,
        "kp_scale": sum(u.kp_scale) / 2,
    }
    unique = []
    for p in [*corners, centre]:
        if p not in unique:
            unique.append(p)
    return unique


def _plant(study: Study, scales: dict[str, float]) -> Any:
    from workbench.plants import plant_for
    from workbench.verify.regions import perturbed

    return perturbed(
        plant_for(study, "design"),
        scales["omega_scale"],
        scales["zeta_scale"],
        scales["kp_scale"],
    )


def plant_task(task: tuple[Study, dict[str, float], int, bool, bool]) -> dict[str, Any]:
    """Picklable unit: the worst case and the error-model check of one plant of the box."""
    import numpy as np

    from workbench.control.matching import error_model
    from workbench.verify.context import tf_error
    from workbench.verify.realisation import triple

    study, scales, budget, search, certify = task
    plant = _plant(study, scales)
    em = error_model(plant, study.mrac)
    sys = triple(em.A_c, em.B_1, em.C_c)
    num = np.polymul(study.mrac.reference_num, [1.0, study.mrac.p0])
    err = tf_error(sys, num, np.asarray(study.mrac.reference_den, float))
    wc = worst_case(study, budget=budget, plant=plant, search=search, certify=certify)
    cert = wc["certificate"] or {
        "bound": None,
        "certified": False,
        "reason": "not certified at this plant (only the worst sampled plant is)",
    }
    return {
        "scales": scales,
        "omega_rad_s": plant.natural_frequencies_rad_s[0],
        "zeta": plant.damping_ratios[0],
        "k_p": plant.k_p,
        "tf_rel_error": err,
        "found": wc["found"],
        "found_method": wc["found_method"],
        "bound": cert["bound"],
        "bound_details": cert,
    }


def robustness(
    study: Study,
    *,
    budget: int,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
) -> dict[str, Any]:
    """``{box, certified, worst_plant, kyp, bound, plants}`` of *study*'s own design.

    Every plant of :func:`box_points` gets the cheap worst case (one simulation of the
    linearised worst signal); the worst of them, and the nominal design plant, are searched
    again with the gradient method (``nominal`` holds the latter).
    """
    box = study.uncertainty.model_dump(mode="json")
    margin = design_margin(study.mrac)
    tasks = [(study, p, budget, False, False) for p in box_points(study)]
    batch = run_tasks(
        plant_task,
        tasks,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        label="design robustness",
        quiet=quiet,
    )
    if batch.interrupted:
        raise KeyboardInterrupt
    plants = [r for r in batch.results if r is not None]

    worst = max(plants, key=lambda r: r["found"]) if plants else None
    nominal_scales = {"omega_scale": 1.0, "zeta_scale": 1.0, "kp_scale": 1.0}
    searched = run_tasks(
        plant_task,
        [(study, nominal_scales, budget, True, False)]
        + ([(study, worst["scales"], budget, True, True)] if worst is not None else []),
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        label="design gradient searches",
        quiet=quiet,
    )
    if searched.interrupted:
        raise KeyboardInterrupt
    nominal = searched.results[0]
    if worst is not None:
        again = searched.results[1]
        if again["found"] < worst["found"]:  # keep the larger of the two lower bounds
            again.update(found=worst["found"], found_method=worst["found_method"])
        worst.update(again)
    tf_ok = bool(plants) and all(r["tf_rel_error"] <= TF_TOL for r in plants)
    bound_certified = False  # no covering argument over the continuum of plants (docstring)
    kyp_ok = margin.margin is not None and tf_ok
    at_worst = None if worst is None else worst["bound"]
    bound_reason = (
        (
            f"certified at the worst sampled plant only (bound {at_worst:.6g}); "
            if at_worst is not None
            else "no certified bound at the worst sampled plant ("
            + str((worst or {}).get("bound_details", {}).get("reason", "none evaluated"))
            + "); "
        )
        + "bounds at sampled plants do not cover the box: no Lipschitz or monotonicity "
        "argument in the plant parameters is implemented"
    )
    return {
        "box": box,
        "certified": bool(kyp_ok and bound_certified),
        "worst_plant": None
        if worst is None
        else {
            "scales": worst["scales"],
            "omega_rad_s": worst["omega_rad_s"],
            "zeta": worst["zeta"],
            "k_p": worst["k_p"],
            "found": worst["found"],
            "found_method": worst["found_method"],
            "bound": worst["bound"],
        },
        "kyp": {
            "certified": kyp_ok,
            "margin": margin.margin,
            "argument": (
                "plant-independent: every plant of the box has (A_c, B_1, C_c) realising "
                "W_m(s)(s + p0), whose strict KYP margin is proven over the rationals; the "
                f"realisation identity checked at {len(plants)} plants (largest relative error "
                f"{max((r['tf_rel_error'] for r in plants), default=math.nan):.2g})"
            ),
        },
        "bound": {
            "certified": bound_certified,
            "reason": bound_reason,
            "largest_found": None if worst is None else worst["found"],
        },
        "plants": plants,
        "nominal": nominal,
    }
