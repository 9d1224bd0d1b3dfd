"""The adaptive certificates of ``worstcase-bounds``, computed by steps of their own.

:func:`~workbench.pipeline.brackets.bound_brackets` certifies every controller at the study's
``dbar`` and the adaptive ones afresh at the study's ``worstcase.region_certified`` (by default
:data:`COSTLY_DBARS`; 10-40 s each). Computed inside that
one step they run one after the other, and that step is the longest of a first ``workbench run``.
So the run plans one step per adaptive controller for its certificates (:func:`costly_groups`,
named by :func:`step_name`, computed by :func:`certificate_step`), which run side by side with
the other steps, and ``worstcase-bounds`` starts after them
(:attr:`~workbench.pipeline.step.Step.after`) and reads them back from the run's shared folder
(:mod:`workbench.pipeline.shared`): exactly the certificates it would have computed (the same
problem, the same key). Alone, it computes them.

This module imports nothing that computes until a certificate is asked for: a run with every step
cached plans these steps too.
"""

from __future__ import annotations

import time

from workbench.control.loop import ADAPTIVE_CONTROLLERS
from workbench.results.record import Result
from workbench.study.model import Study

#: The default dbar at which methods without a cheap sweep (the adaptive bounds) are certified
#: afresh (the default of the study's ``worstcase.region_certified``).
COSTLY_DBARS = (1.0, 2.0)


def costly_points(study: Study, *, exclude: tuple[str, ...] = ()) -> list[tuple[str, float]]:
    """The ``(controller, dbar)`` of the adaptive certificates ``worstcase-bounds`` asks for.

    Each adaptive controller at the study's ``dbar``, then at each of its
    ``worstcase.region_certified``;
    *exclude* names controllers whose certificate at the study's ``dbar`` another step of the
    run computes (``worstcase-<controller>``).
    """
    own = float(study.worstcase.dbar)
    points: list[tuple[str, float]] = []
    for controller in ADAPTIVE_CONTROLLERS:
        for dbar in (own, *study.worstcase.region_certified):
            if (controller, dbar) in points or (dbar == own and controller in exclude):
                continue
            points.append((controller, float(dbar)))
    return points


def costly_groups(
    study: Study, *, exclude: tuple[str, ...] = ()
) -> list[tuple[str, tuple[float, ...]]]:
    """:func:`costly_points` by controller: ``(controller, its dbar values in order)``.

    One step computes a controller's certificates one after the other, in one process: the
    second reuses what the first built (the loop, its simulators and compiled functions),
    which a process of its own would build again.
    """
    groups: dict[str, list[float]] = {}
    for controller, dbar in costly_points(study, exclude=exclude):
        groups.setdefault(controller, []).append(dbar)
    return [(controller, tuple(dbars)) for controller, dbars in groups.items()]


def step_name(controller: str) -> str:
    """The step computing *controller*'s certificates, e.g. ``certify-mrac``."""
    return f"certify-{controller}"


def certificate_step(study: Study, *, controller: str, dbars: list[float]) -> Result:
    """The certificates of *controller* on the study's worst-case problem at each of *dbars*.

    The problem is the one ``worstcase-bounds`` builds (objective ``peak``, the study's plant
    and horizon, ``dbar`` replaced), certified through
    :func:`~workbench.pipeline.shared.certify_shared`, so that the other steps of the run read
    them instead of computing them.

    Returns
    -------
    Result
        ``kind = "bound_certificates"``; data ``controller``, ``certificates`` (per dbar, in
        order: ``dbar``, ``bound`` (None when not certified), ``certified``, ``method``,
        ``reason``, ``wall_s``), ``horizon_s``, ``wall_s``.
    """
    from workbench.pipeline.shared import certify_shared
    from workbench.worstcase.problem import build_problem

    t0 = time.perf_counter()
    problem = build_problem(study, controller=controller, objective="peak")
    rows = []
    for dbar in dbars:
        t1 = time.perf_counter()
        cert = certify_shared(
            study.hash, problem if dbar == problem.dbar else problem.with_dbar(dbar)
        )
        rows.append(
            {
                "dbar": float(dbar),
                "bound": cert.bound if cert.certified else None,
                "certified": cert.certified,
                "method": cert.method,
                "reason": cert.reason,
                "wall_s": time.perf_counter() - t1,
            }
        )
    data = {
        "controller": controller,
        "certificates": rows,
        "horizon_s": problem.horizon,
        "wall_s": time.perf_counter() - t0,
    }
    return Result.create("bound_certificates", data, study_name=study.name, study_hash=study.hash)
