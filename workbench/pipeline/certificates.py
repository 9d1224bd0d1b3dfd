"""The adaptive certificates of ``worstcase-bounds``, each computed by a step of its own.

:func:`~workbench.pipeline.brackets.bound_brackets` certifies every controller at the study's
``dbar`` and the adaptive ones afresh at :data:`COSTLY_DBARS` (10-40 s each). Computed inside that
one step they run one after the other, and that step is the longest of a first ``workbench run``.
So the run plans one step per certificate (:func:`costly_points`, named by
:func:`step_name`, computed by :func:`certificate_step`), which run side by side with the other
steps, and ``worstcase-bounds`` starts after them (:attr:`~workbench.pipeline.runner.Step.after`)
and reads them back from the run's shared folder (:mod:`workbench.pipeline.shared`), exactly the
certificates it would have computed (the same problem, the same key). Alone, it computes them.

This module imports nothing that computes until a certificate is asked for: a run with every step
cached plans these steps too.
"""

from __future__ import annotations

import time

from workbench.control.loop import ADAPTIVE_CONTROLLERS
from workbench.results.record import Result
from workbench.study.model import Study

#: The dbar at which methods without a cheap sweep (the adaptive bounds) are certified afresh.
COSTLY_DBARS = (1.0, 2.0)


def costly_points(study: Study, *, exclude: tuple[str, ...] = ()) -> list[tuple[str, float]]:
    """The ``(controller, dbar)`` of the adaptive certificates ``worstcase-bounds`` asks for.

    Each adaptive controller at the study's ``dbar``, then at each of :data:`COSTLY_DBARS`;
    *exclude* names controllers whose certificate at the study's ``dbar`` another step of the
    run computes (``worstcase-<controller>``).
    """
    own = float(study.worstcase.dbar)
    points: list[tuple[str, float]] = []
    for controller in ADAPTIVE_CONTROLLERS:
        for dbar in (own, *COSTLY_DBARS):
            if (controller, dbar) in points or (dbar == own and controller in exclude):
                continue
            points.append((controller, float(dbar)))
    return points


def step_name(controller: str, dbar: float) -> str:
    """The step computing *controller*'s certificate at *dbar*, e.g. ``certify-mrac-dbar2``."""
    return f"certify-{controller}-dbar{dbar:g}"


def certificate_step(study: Study, *, controller: str, dbar: float) -> Result:
    """The certificate of *controller* on the study's worst-case problem at *dbar*.

    The problem is the one ``worstcase-bounds`` builds (objective ``peak``, the study's plant
    and horizon, ``dbar`` replaced), certified through
    :func:`~workbench.pipeline.shared.certify_shared`, so that the other steps of the run read
    it instead of computing it.

    Returns
    -------
    Result
        ``kind = "bound_certificate"``; data ``controller``, ``dbar``, ``bound`` (None when not
        certified), ``certified``, ``method``, ``reason``, ``horizon_s``, ``wall_s``.
    """
    from workbench.pipeline.shared import certify_shared
    from workbench.worstcase.problem import build_problem

    t0 = time.perf_counter()
    problem = build_problem(study, controller=controller, objective="peak")
    if dbar != problem.dbar:
        problem = problem.with_dbar(dbar)
    cert = certify_shared(study.hash, problem)
    data = {
        "controller": controller,
        "dbar": float(dbar),
        "bound": cert.bound if cert.certified else None,
        "certified": cert.certified,
        "method": cert.method,
        "reason": cert.reason,
        "horizon_s": problem.horizon,
        "wall_s": time.perf_counter() - t0,
    }
    return Result.create("bound_certificate", data, study_name=study.name, study_hash=study.hash)
