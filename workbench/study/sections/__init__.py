"""The sections of a study file, one module per group of tables.

:mod:`~workbench.study.sections.beam` (beam, patches, Table III, calibration),
:mod:`~workbench.study.sections.control` (plant options, MRAC, SMC),
:mod:`~workbench.study.sections.runs` (simulation, scenarios and their signals, worst case, sweeps)
and :mod:`~workbench.study.sections.design` (design ranges and the uncertainty box).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "CALIBRATION_PARAMETERS",
    "Beam",
    "Calibration",
    "PaperReference",
    "Patch",
    "Patches",
    "Table3",
    "Mrac",
    "PlantOptions",
    "Smc",
    "StateSpaceData",
    "Excitation",
    "Noise",
    "Reference",
    "Scenario",
    "Simulation",
    "Sweep",
    "WorstCase",
    "DESIGN_PARAMETERS",
    "Design",
    "Uncertainty",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.study.sections.beam import (
        CALIBRATION_PARAMETERS,
        Beam,
        Calibration,
        PaperReference,
        Patch,
        Patches,
        Table3,
    )
    from workbench.study.sections.control import Mrac, PlantOptions, Smc, StateSpaceData
    from workbench.study.sections.design import DESIGN_PARAMETERS, Design, Uncertainty
    from workbench.study.sections.runs import (
        Excitation,
        Noise,
        Reference,
        Scenario,
        Simulation,
        Sweep,
        WorstCase,
    )

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "CALIBRATION_PARAMETERS": "workbench.study.sections.beam",
        "Beam": "workbench.study.sections.beam",
        "Calibration": "workbench.study.sections.beam",
        "PaperReference": "workbench.study.sections.beam",
        "Patch": "workbench.study.sections.beam",
        "Patches": "workbench.study.sections.beam",
        "Table3": "workbench.study.sections.beam",
        "Mrac": "workbench.study.sections.control",
        "PlantOptions": "workbench.study.sections.control",
        "Smc": "workbench.study.sections.control",
        "StateSpaceData": "workbench.study.sections.control",
        "Excitation": "workbench.study.sections.runs",
        "Noise": "workbench.study.sections.runs",
        "Reference": "workbench.study.sections.runs",
        "Scenario": "workbench.study.sections.runs",
        "Simulation": "workbench.study.sections.runs",
        "Sweep": "workbench.study.sections.runs",
        "WorstCase": "workbench.study.sections.runs",
        "DESIGN_PARAMETERS": "workbench.study.sections.design",
        "Design": "workbench.study.sections.design",
        "Uncertainty": "workbench.study.sections.design",
    },
)
