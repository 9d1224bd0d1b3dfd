"""The search for the worst-case disturbance: local, global and random, and re-simulation.

:mod:`~workbench.worstcase.search.ocp` (CasADi + IPOPT / sign-of-gradient direct optimal control),
:mod:`~workbench.worstcase.search.global_search` (differential evolution over signal families, and
the random baseline), :mod:`~workbench.worstcase.search.resimulation` (CVODES re-simulation
restarted at the signal's jumps) and :mod:`~workbench.worstcase.search.driver` (one method run on a
problem, its bounds and summary, ``workbench worstcase``).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "run_method",
    "summarise",
    "solve_ocp",
    "random_search",
    "family_signal",
    "cvodes_cells",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.worstcase.search.driver import run_method, summarise
    from workbench.worstcase.search.global_search import family_signal, random_search
    from workbench.worstcase.search.ocp import solve_ocp
    from workbench.worstcase.search.resimulation import cvodes_cells

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "run_method": "workbench.worstcase.search.driver",
        "summarise": "workbench.worstcase.search.driver",
        "solve_ocp": "workbench.worstcase.search.ocp",
        "random_search": "workbench.worstcase.search.global_search",
        "family_signal": "workbench.worstcase.search.global_search",
        "cvodes_cells": "workbench.worstcase.search.resimulation",
    },
)
