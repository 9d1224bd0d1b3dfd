"""The run of a whole study and its steps, and the studies built from many runs.

:mod:`~workbench.pipeline.run` (``workbench run``: the plan of steps, their cache and the report),
:mod:`~workbench.pipeline.runner` (the steps, each a :class:`~workbench.pipeline.step.Step`,
reused or computed over worker processes, :mod:`~workbench.pipeline.triage` deciding which),
:mod:`~workbench.pipeline.brackets` (found against certified bounds over disturbance levels, the
certified region), :mod:`~workbench.pipeline.studies` (the worst-case studies of the report:
high-frequency share, cross-plant, drift), :mod:`~workbench.pipeline.sweeps` (``workbench
sweep``, its points validated by :mod:`~workbench.pipeline.sweep_points`) and
:mod:`~workbench.pipeline.shared` (certificates shared between steps of one run).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "Step",
    "execute",
    "estimate_seconds",
    "plan_steps",
    "bound_brackets",
    "certified_region",
    "worstcase_studies",
    "cross_study",
    "drift_study",
    "plant_study",
    "evaluate_point",
    "scenario_metrics",
    "worstcase_metrics",
    "certify_shared",
    "run_folder",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.pipeline.brackets import bound_brackets, certified_region
    from workbench.pipeline.run import plan_steps
    from workbench.pipeline.runner import estimate_seconds, execute
    from workbench.pipeline.shared import certify_shared, run_folder
    from workbench.pipeline.step import Step
    from workbench.pipeline.studies import cross_study, drift_study, plant_study, worstcase_studies
    from workbench.pipeline.sweeps import evaluate_point, scenario_metrics, worstcase_metrics

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Step": "workbench.pipeline.step",
        "execute": "workbench.pipeline.runner",
        "estimate_seconds": "workbench.pipeline.runner",
        "plan_steps": "workbench.pipeline.run",
        "bound_brackets": "workbench.pipeline.brackets",
        "certified_region": "workbench.pipeline.brackets",
        "worstcase_studies": "workbench.pipeline.studies",
        "cross_study": "workbench.pipeline.studies",
        "drift_study": "workbench.pipeline.studies",
        "plant_study": "workbench.pipeline.studies",
        "evaluate_point": "workbench.pipeline.sweeps",
        "scenario_metrics": "workbench.pipeline.sweeps",
        "worstcase_metrics": "workbench.pipeline.sweeps",
        "certify_shared": "workbench.pipeline.shared",
        "run_folder": "workbench.pipeline.shared",
    },
)
