"""Simulation: signals, integrators, JIT, batches, Monte Carlo, scenarios.

Modules
-------
:mod:`workbench.sim.signals`
    Scenario disturbances and references (excitation, noise, chirps, step times).
:mod:`workbench.sim.jit.compile`, :mod:`workbench.sim.jit.lanes`
    Compiled C loops of a CasADi step, cached by the expression's hash.
:mod:`workbench.sim.jit.index`
    Compiled simulators found by what they are built from, without building them again.
:mod:`workbench.sim.integrators`
    RK4 and CVODES simulators of a closed loop.
:mod:`workbench.sim.reuse`
    The per-process cache of built simulators, keyed by what they are built from.
:mod:`workbench.sim.simulate`
    One scenario run (:class:`~workbench.sim.simulate.Trajectory`) and batches of runs.
:mod:`workbench.sim.monte_carlo`
    Per-seed metrics of many runs over forked processes.
:mod:`workbench.sim.scenario`
    Every controller on one scenario: metrics, the paper's claim, ``workbench simulate``.
:mod:`workbench.bench.sim`
    The closed-loop and Monte Carlo benchmarks of ``workbench bench``.
"""
