"""Study sections of the physical beam: the beam and its PZT patches, the paper's printed modes
(Table III, for comparison only) and the calibration against them (``[beam]``, ``[paper]``,
``[calibration]``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from workbench.runtime.limits import MAX_ELEMENTS
from workbench.study.fields import Floats, StudyModel


class Patch(StudyModel):
    """A rectangular PZT wafer bonded on one face of the beam (Table II)."""

    start: float = Field(ge=0)  # m, distance of the clamped-side edge from the clamp
    length: float = Field(gt=0)  # m
    width: float = Field(gt=0)  # m
    thickness: float = Field(gt=0)  # m, t_p
    face: Literal["top", "bottom"]
    youngs_modulus: float = Field(gt=0)  # N/m^2, E_p
    density: float = Field(gt=0)  # kg/m^3, rho_p
    d31: float  # m/V, piezoelectric charge coefficient (non-zero, see study_checks)
    permittivity: float = Field(gt=0)  # F/m (printed as N/V^2), epsilon_3^T


class Patches(StudyModel):
    actuator: Patch
    sensor: Patch


class Beam(StudyModel):
    """Aluminium cantilever, clamped at x = 0 (Table I)."""

    length: float = Field(gt=0)  # m, L
    width: float = Field(gt=0)  # m, W
    thickness: float = Field(gt=0)  # m, T
    density: float = Field(gt=0)  # kg/m^3, rho
    youngs_modulus: float = Field(gt=0)  # N/m^2, E
    elements: int = Field(ge=1, le=MAX_ELEMENTS)
    mesh: Literal["uniform", "conforming"] = "uniform"  # nodes at patch edges or not
    patches: Patches


class Table3(StudyModel):
    """The paper's printed modal results, kept only for comparison."""

    bare_rad_s: Floats
    bare_hz: Floats
    with_patches_rad_s: Floats
    with_patches_hz: Floats
    measured_fundamental_hz: float = Field(gt=0)


class PaperReference(StudyModel):
    table3: Table3


CALIBRATION_PARAMETERS = (
    "beam.thickness",
    "beam.youngs_modulus",
    "beam.length",
    "beam.density",
    "beam.patches.actuator.thickness",
)


class Calibration(StudyModel):
    mode: Literal["as_given", "calibrated"] = "as_given"
    parameter: Literal[
        "beam.thickness",
        "beam.youngs_modulus",
        "beam.length",
        "beam.density",
        "beam.patches.actuator.thickness",
    ] = "beam.thickness"
    target: Literal["table3_bare", "table3_with_patches", "measured_fundamental"] = "table3_bare"
    modes: int = Field(default=3, ge=1, le=3)
