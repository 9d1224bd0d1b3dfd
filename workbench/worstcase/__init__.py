"""Worst-case bounded disturbance search and the analytic bounds that validate it.

Modules: :mod:`~workbench.worstcase.problem` (the problem every method shares),
:mod:`~workbench.worstcase.grid` (its disturbance grid, ``"auto"`` from the loop's fastest pole),
:mod:`~workbench.worstcase.search.resimulation` (CVODES re-simulation restarted at the signal's
jumps),
:mod:`~workbench.worstcase.search.ocp` (CasADi + IPOPT / sign-of-gradient direct optimal control),
:mod:`~workbench.worstcase.search.global_search` (differential evolution over signal families,
random
baseline), :mod:`~workbench.worstcase.linear.bounds` (l1 and H-infinity bounds of linear loops),
:mod:`~workbench.worstcase.search.driver` (``workbench worstcase``),
:mod:`~workbench.pipeline.studies`
(:func:`~workbench.pipeline.studies.worstcase_studies` for the report) and
:mod:`~workbench.bench.worstcase` (``worstcase_linear``, ``falsification_peer``).
"""
