"""Worst-case bounded disturbances: the problem, searches for the worst one and certified bounds.

:mod:`~workbench.worstcase.problem` (the problem every method shares, :class:`WorstCaseProblem`),
:mod:`~workbench.worstcase.grid` (its disturbance grid, ``"auto"`` from the loop's fastest pole),
:mod:`~workbench.worstcase.tracking` (the simulation budget and the best signal so far) and
:mod:`~workbench.worstcase.record` (:func:`worst_case`: found against bound, as a
:class:`WorstCase`); the sub-packages :mod:`~workbench.worstcase.search` (optimal control,
differential evolution, random baseline, re-simulation, ``workbench worstcase``),
:mod:`~workbench.worstcase.linear` (affine loops, l1 and H-infinity bounds),
:mod:`~workbench.worstcase.validated` (ball-arithmetic l1 norms, enclosures, the float side) and
:mod:`~workbench.worstcase.certify` (the certificates: linear loops, the fixed controller with SMC,
the adaptive loops, uncertainty boxes). The report's worst-case studies are
:func:`workbench.pipeline.studies.worstcase_studies`; the benchmarks
:mod:`workbench.bench.worstcase`.
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "WorstCase",
    "worst_case",
    "LINEAR_CONTROLLERS",
    "METHODS",
    "OBJECTIVES",
    "Response",
    "WorstCaseProblem",
    "build_problem",
    "AUTO",
    "Grid",
    "resolve_grid",
    "BudgetExhausted",
    "SearchOutcome",
    "Tracker",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.grid import AUTO, Grid, resolve_grid
    from workbench.worstcase.problem import (
        LINEAR_CONTROLLERS,
        METHODS,
        OBJECTIVES,
        Response,
        WorstCaseProblem,
        build_problem,
    )
    from workbench.worstcase.record import WorstCase, worst_case
    from workbench.worstcase.tracking import BudgetExhausted, SearchOutcome, Tracker

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "WorstCase": "workbench.worstcase.record",
        "worst_case": "workbench.worstcase.record",
        "LINEAR_CONTROLLERS": "workbench.worstcase.problem",
        "METHODS": "workbench.worstcase.problem",
        "OBJECTIVES": "workbench.worstcase.problem",
        "Response": "workbench.worstcase.problem",
        "WorstCaseProblem": "workbench.worstcase.problem",
        "build_problem": "workbench.worstcase.problem",
        "AUTO": "workbench.worstcase.grid",
        "Grid": "workbench.worstcase.grid",
        "resolve_grid": "workbench.worstcase.grid",
        "BudgetExhausted": "workbench.worstcase.tracking",
        "SearchOutcome": "workbench.worstcase.tracking",
        "Tracker": "workbench.worstcase.tracking",
    },
)
