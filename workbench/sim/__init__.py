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

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "scenario_signals",
    "excitation_signal",
    "reference_signal",
    "noise_signal",
    "rk4_simulator",
    "cvodes_simulator",
    "Trajectory",
    "BatchRuns",
    "simulate_scenario",
    "simulate_batch",
    "find_divergence",
    "run_scenario",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.sim.integrators import cvodes_simulator, rk4_simulator
    from workbench.sim.scenario import run_scenario
    from workbench.sim.signals import (
        excitation_signal,
        noise_signal,
        reference_signal,
        scenario_signals,
    )
    from workbench.sim.simulate import (
        BatchRuns,
        Trajectory,
        find_divergence,
        simulate_batch,
        simulate_scenario,
    )

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "scenario_signals": "workbench.sim.signals",
        "excitation_signal": "workbench.sim.signals",
        "reference_signal": "workbench.sim.signals",
        "noise_signal": "workbench.sim.signals",
        "rk4_simulator": "workbench.sim.integrators",
        "cvodes_simulator": "workbench.sim.integrators",
        "Trajectory": "workbench.sim.simulate",
        "BatchRuns": "workbench.sim.simulate",
        "simulate_scenario": "workbench.sim.simulate",
        "simulate_batch": "workbench.sim.simulate",
        "find_divergence": "workbench.sim.simulate",
        "run_scenario": "workbench.sim.scenario",
    },
)
