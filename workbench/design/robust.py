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
    A certified bound on the worst-case peak of ``mrac_smc`` for every plant of the box, by
    branch and bound over sub-boxes
    (:func:`workbench.worstcase.certify.box.branch_and_bound.box_bound`:
    each sub-box's plants are its centre plant plus a bounded input perturbation, carried
    through the excursion fixed point and re-checked in exact and ball arithmetic; the leaves are
    checked exactly to tile the box). Within the certificate budget it either covers the whole
    box (``certified`` true, the bound is the largest leaf's) or reports the fraction it covered
    and why the rest is open (``bound`` None). Beside it, the peak the search *finds* at each
    corner and the centre of the box (lower bounds); ``worst_plant`` is the sampled plant with
    the largest found peak, ``worst_box`` the leaf with the largest certified bound.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

from workbench.design.evaluate import certify_task, worst_case
from workbench.design.journal import run_tasks
from workbench.design.margin import design_margin
from workbench.study.model import Study

TF_TOL = 1e-8
#: The relative gap the box's tightening stops at: once the usual tightening is spent, the worst
#: leaves are split further while the largest leaf's bound is above the found worst peak over
#: the box (``worst_plant``) divided by GAP, so that found / bound reaches GAP where the budget
#: allows, and no certificate is spent beyond it.
GAP = 0.9
#: The default budget of the box's sub-box certificates: the cover and the usual tightening of
#: :data:`~workbench.worstcase.certify.box.branch_and_bound.MAX_BOXES`, and up to 128 more
#: halves for the gap. Measured on the paper's redesign (+-20 % box, found 0.0100447): the usual
#: 64 end at 0.0121694 (found / bound 0.825, 29.9 s), 96 at 0.0115431 (0.870, 40.1 s), 128 at
#: 0.0112843 (0.890, 49.9 s), 160 at 0.0110803 (0.907, 59.8 s); most of the time is the
#: validated re-check of the final leaves (48 of them after 64 certificates, 96 after 160).
BOX_BUDGET = 192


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
    from workbench.plant.from_study import plant_for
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


UNITS: dict[str, Callable[[Any], Any]] = {"plant": plant_task, "certify": certify_task}


def unit_task(task: tuple[str, Any]) -> Any:
    """Picklable unit: ``(name, task)`` run by ``UNITS[name]`` (:func:`plant_task` or
    :func:`~workbench.design.evaluate.certify_task`), so that both share one batch."""
    name, inner = task
    return UNITS[name](inner)


def robustness(
    study: Study,
    *,
    budget: int,
    box_budget: int | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    also: list[tuple[Study, dict[str, float] | None, bool]] | None = None,
) -> dict[str, Any]:
    """``{box, certified, worst_plant, kyp, bound, plants}`` of *study*'s own design.

    Every plant of :func:`box_points` gets the cheap worst case (one simulation of the
    linearised worst signal); the worst of them, and the nominal design plant, are searched
    again with the gradient method (``nominal`` holds the latter). The certified bound over
    the box takes at most *box_budget* sub-box certificates (default :data:`BOX_BUDGET`), its
    tightening stopping at the gap :data:`GAP` to the worst plant's found peak. *also*: tasks of
    :func:`~workbench.design.evaluate.certify_task` (another design's certificate) to run in
    the batch of the worst plant's search, whose one long task would otherwise leave a core
    idle; their results are ``also``, in order.

    The batches: the nominal plant's gradient search with the cheap worst cases (the longest
    task first), then the worst plant's search and certificate with *also*.
    """
    from workbench.design.bound import box_certificate
    from workbench.worstcase.certify.box.branch_and_bound import MAX_BOXES
    from workbench.worstcase.certify.box.tighten import TIGHTEN

    box = study.uncertainty.model_dump(mode="json")
    margin = design_margin(study.mrac)
    nominal_scales = {"omega_scale": 1.0, "zeta_scale": 1.0, "kp_scale": 1.0}
    tasks = [(study, nominal_scales, budget, True, False)]
    tasks += [(study, p, budget, False, False) for p in box_points(study)]
    results = run_tasks(
        plant_task,
        tasks,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        label="design robustness",
        quiet=quiet,
    ).finished()
    nominal = results[0]
    plants = [r for r in results[1:] if r is not None]

    worst = max(plants, key=lambda r: r["found"]) if plants else None
    extra = [("certify", t) for t in also or []]
    searched = run_tasks(
        unit_task,
        ([("plant", (study, worst["scales"], budget, True, True))] if worst is not None else [])
        + extra,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        label="design gradient searches",
        quiet=quiet,
    ).finished()
    others = searched[len(searched) - len(extra) :]
    if worst is not None:
        again = searched[0]
        if again["found"] < worst["found"]:  # keep the larger of the two lower bounds
            again.update(found=worst["found"], found_method=worst["found_method"])
        worst.update(again)
    tf_ok = bool(plants) and all(r["tf_rel_error"] <= TF_TOL for r in plants)
    kyp_ok = margin.margin is not None and tf_ok
    box_budget = BOX_BUDGET if box_budget is None else box_budget
    largest_found = None if worst is None else worst["found"]
    cover = MAX_BOXES - TIGHTEN  # the cover's share of the default budget; the rest tightens
    covering = box_certificate(
        study,
        runner=run_tasks,
        max_boxes=box_budget,
        tighten=max(TIGHTEN, box_budget - cover),
        target=None if not largest_found else largest_found / GAP,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        quiet=quiet,
    )
    bound_certified = bool(covering.certified)
    reason = covering.reason
    if (
        bound_certified
        and largest_found is not None
        and covering.bound is not None
        and largest_found > covering.bound
    ):
        bound_certified = False  # a found peak above a proven bound: a defect, never hidden
        reason = (
            f"inconsistent: a found peak {largest_found:.6g} exceeds the box bound "
            f"{covering.bound:.6g}"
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
            "bound": covering.bound if bound_certified else None,
            "reason": None if bound_certified else reason,
            "method": covering.method,
            "argument": covering.argument,
            "covered_fraction": covering.covered_fraction,
            "certificates": covering.certificates,
            "tightening_certificates": covering.tightening_certificates,
            "cover_bound": covering.cover_bound,
            "initial_depth": covering.initial_depth,
            "probes": covering.probes,
            "storage_pieces": covering.storage_pieces,
            "budget": box_budget,
            "worst_box": covering.worst_box,
            "factor": covering.factor,
            "leaves": [
                {k: r.get(k) for k in ("box", "bound", "gains", "start", "warm", "wall_s")}
                for r in covering.leaves
            ],
            "largest_found": largest_found,
            "wall_s": covering.wall_s,
        },
        "plants": plants,
        "nominal": nominal,
        "also": others,
    }
