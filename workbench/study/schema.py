"""The typed whole of a study file: :class:`Study`, its sections assembled, and its hash.

The sections themselves live in :mod:`workbench.study.sections`; loading, validation and
overrides in :mod:`workbench.study.model`, which re-exports :class:`Study`. The cross-field rules
(:mod:`workbench.study.rules`) read a :class:`Study` from here, so neither of them imports the
other's loader.
"""

from __future__ import annotations

import hashlib
import json
from typing import Annotated

from pydantic import BeforeValidator, Field

from workbench.errors import ParameterError, describe, did_you_mean
from workbench.study.fields import Name, StudyModel, list_to_tuple
from workbench.study.sections.beam import Beam, Calibration, PaperReference
from workbench.study.sections.control import Mrac, PlantOptions, Smc
from workbench.study.sections.design import Design, Uncertainty
from workbench.study.sections.runs import Scenario, Simulation, Sweep, WorstCase

__all__ = ["Study", "StudyInfo"]


class StudyInfo(StudyModel):
    name: Name
    title: str = Field(default="", max_length=200)
    description: str = Field(default="", max_length=4000)


class Study(StudyModel):
    """A whole study, as loaded from TOML. Frozen; :attr:`hash` identifies its content."""

    study: StudyInfo
    beam: Beam
    paper: PaperReference
    calibration: Calibration = Calibration()
    plant: PlantOptions = PlantOptions()
    mrac: Mrac
    smc: Smc
    simulation: Simulation
    scenarios: dict[Name, Scenario] = Field(min_length=1)
    worstcase: WorstCase
    sweeps: Annotated[tuple[Sweep, ...], BeforeValidator(list_to_tuple)] = ()
    design: Design = Design()
    uncertainty: Uncertainty = Uncertainty()

    @property
    def name(self) -> str:
        return self.study.name

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical JSON of every field."""
        text = json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def scenario(self, name: str) -> Scenario:
        """The scenario called *name*, or a ParameterError listing the known ones."""
        if name not in self.scenarios:
            raise ParameterError(
                f"scenario must be one of {sorted(self.scenarios)}, got {describe(name)}"
                + did_you_mean(name, list(self.scenarios))
            )
        return self.scenarios[name]

    def eta_for(self, scenario: str) -> float:
        """The SMC gain a scenario uses (its own ``eta`` if given, else ``smc.eta``)."""
        own = self.scenario(scenario).eta
        return self.smc.eta if own is None else own
