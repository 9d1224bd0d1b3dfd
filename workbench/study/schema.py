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
from workbench.study.fields import Name, StudyModel, list_to_tuple, unit
from workbench.study.sections.beam import Beam, Calibration, PaperReference
from workbench.study.sections.control import Mrac, PlantOptions, Smc
from workbench.study.sections.design import Design, Uncertainty
from workbench.study.sections.runs import Scenario, Simulation, Sweep, WorstCase

__all__ = ["Study", "StudyInfo"]


class StudyInfo(StudyModel):
    """What the study is: its name (also the reports folder's name) and a title."""

    name: Name = Field(
        description="The study's name: letters, digits, '_', '.', '-' (a folder name).",
        json_schema_extra=unit("-"),
    )
    title: str = Field(
        default="", max_length=200, description="A one-line title.", json_schema_extra=unit("-")
    )
    description: str = Field(
        default="",
        max_length=4000,
        description="What the study is about.",
        json_schema_extra=unit("-"),
    )


class Study(StudyModel):
    """A whole study, as loaded from TOML. Frozen; :attr:`hash` identifies its content."""

    study: StudyInfo = Field(description="Name, title and description.")
    beam: Beam = Field(description="The beam and its PZT patches (Tables I and II).")
    paper: PaperReference = Field(description="The paper's printed results, for comparison.")
    calibration: Calibration = Field(
        default=Calibration(), description="Optional fit of one parameter to printed modes."
    )
    plant: PlantOptions = Field(
        default=PlantOptions(), description="The design and truth plants built from the beam."
    )
    mrac: Mrac = Field(description="The model-reference adaptive controller.")
    smc: Smc = Field(description="The smooth sliding-mode compensator.")
    simulation: Simulation = Field(description="Integration settings.")
    scenarios: dict[Name, Scenario] = Field(
        min_length=1, description="Named scenarios: [scenarios.NAME] tables."
    )
    worstcase: WorstCase = Field(description="The worst-case disturbance search.")
    sweeps: Annotated[tuple[Sweep, ...], BeforeValidator(list_to_tuple)] = Field(
        default=(), description="Parameter sweeps shown in the report: [[sweeps]] entries."
    )
    design: Design = Field(default=Design(), description="`workbench design`: the re-tuning.")
    uncertainty: Uncertainty = Field(
        default=Uncertainty(), description="The plant uncertainty box designs must cover."
    )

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
