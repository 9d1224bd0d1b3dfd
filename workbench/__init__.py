"""Beam workbench: rebuild, simulate, verify and stress-test Fei's adaptive vibration control.

The public Python API, in the order of the pipeline (study -> plant -> loop -> simulate, prove,
worst case, export -> report)::

    import workbench as wb

    study = wb.load_study()                                   # the paper's study
    short = wb.with_overrides(study, {"scenarios.fig2.duration": 10.0})
    plant = wb.plant_for(study, "design")                     # or "truth"
    own = wb.with_plant(study, "design", my_statespace)       # verify your own plant
    loop = wb.build_closed_loop(study, controller="mrac_smc", plant=plant)
    tr = wb.simulate_scenario(short, "fig2", "mrac_smc")      # a Trajectory
    table = wb.run_scenario(short, "fig2")                    # every controller, both plants
    runs = wb.monte_carlo(study, "fig3", "mrac_smc", [1, 2, 3])
    claims = wb.prove(study)                                  # list of Claim
    wc = wb.worst_case(study, controller="fixed")             # WorstCase: found <= bound
    files = wb.export_models(study, fmt="json", out="models")
    wb.run(study)                                             # everything, and the report

Names are imported on first use (``import workbench`` itself loads none of CasADi, cvxpy or
matplotlib). Errors in what you pass raise :class:`ParameterError`, naming the argument.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    "load_study": "workbench.study.model",
    "with_overrides": "workbench.study.model",
    "plant_for": "workbench.plant.from_study",
    "with_plant": "workbench.plant.from_study",
    "Plant": "workbench.plant.model",
    "build_closed_loop": "workbench.control.loop",
    "simulate_scenario": "workbench.sim.simulate",
    "Trajectory": "workbench.sim.simulate",
    "run_scenario": "workbench.sim.scenario",
    "monte_carlo": "workbench.sim.monte_carlo",
    "prove": "workbench.verify.claims",
    "Claim": "workbench.verify.claim",
    "Verdict": "workbench.verify.claim",
    "worst_case": "workbench.worstcase.record",
    "WorstCase": "workbench.worstcase.record",
    "export_models": "workbench.export.write",
    "run": "workbench.pipeline.run",
    "ParameterError": "workbench.errors",
}

__all__ = [
    "__version__",
    "load_study",
    "with_overrides",
    "plant_for",
    "with_plant",
    "Plant",
    "build_closed_loop",
    "simulate_scenario",
    "Trajectory",
    "run_scenario",
    "monte_carlo",
    "prove",
    "Claim",
    "Verdict",
    "worst_case",
    "WorstCase",
    "export_models",
    "run",
    "ParameterError",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.control.loop import build_closed_loop
    from workbench.errors import ParameterError
    from workbench.export.write import export_models
    from workbench.pipeline.run import run
    from workbench.plant.from_study import plant_for, with_plant
    from workbench.plant.model import Plant
    from workbench.sim.monte_carlo import monte_carlo
    from workbench.sim.scenario import run_scenario
    from workbench.sim.simulate import Trajectory, simulate_scenario
    from workbench.study.model import load_study, with_overrides
    from workbench.verify.claim import Claim, Verdict
    from workbench.verify.claims import prove
    from workbench.worstcase.record import WorstCase, worst_case


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
