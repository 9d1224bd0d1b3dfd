"""Study sections of the physical beam: the beam and its PZT patches, the paper's printed modes
(Table III, for comparison only) and the calibration against them (``[beam]``, ``[paper]``,
``[calibration]``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from workbench.runtime.limits import MAX_ELEMENTS
from workbench.study.fields import Floats, StudyModel, unit


class Patch(StudyModel):
    """A rectangular PZT wafer bonded on one face of the beam (Table II)."""

    start: float = Field(
        ge=0,
        description="Distance of the wafer's clamped-side edge from the clamp.",
        json_schema_extra=unit("m"),
    )
    length: float = Field(
        gt=0, description="Wafer length along the beam, L_p.", json_schema_extra=unit("m")
    )
    width: float = Field(gt=0, description="Wafer width, W_p.", json_schema_extra=unit("m"))
    thickness: float = Field(gt=0, description="Wafer thickness, t_p.", json_schema_extra=unit("m"))
    face: Literal["top", "bottom"] = Field(
        description="The face of the beam the wafer is bonded on.", json_schema_extra=unit("-")
    )
    youngs_modulus: float = Field(
        gt=0, description="Young's modulus of the PZT, E_p.", json_schema_extra=unit("N/m^2")
    )
    density: float = Field(
        gt=0, description="Density of the PZT, rho_p.", json_schema_extra=unit("kg/m^3")
    )
    d31: float = Field(
        description="Piezoelectric charge coefficient d31 (non-zero).",
        json_schema_extra=unit("m/V"),
    )
    permittivity: float = Field(
        gt=0,
        description="Permittivity epsilon_3^T of the PZT (the paper prints the unit as N/V^2).",
        json_schema_extra=unit("F/m"),
    )


class Patches(StudyModel):
    """The two PZT wafers: the actuator (driven by u) and the sensor (its voltage is y)."""

    actuator: Patch = Field(description="The actuator wafer, driven by the control voltage u.")
    sensor: Patch = Field(description="The sensor wafer, whose voltage is the measured output.")


class Beam(StudyModel):
    """The cantilever beam, clamped at x = 0 (Table I: the paper's aluminium beam)."""

    length: float = Field(gt=0, description="Beam length, L.", json_schema_extra=unit("m"))
    width: float = Field(gt=0, description="Beam width, W.", json_schema_extra=unit("m"))
    thickness: float = Field(gt=0, description="Beam thickness, T.", json_schema_extra=unit("m"))
    density: float = Field(gt=0, description="Beam density, rho.", json_schema_extra=unit("kg/m^3"))
    youngs_modulus: float = Field(
        gt=0, description="Young's modulus of the beam, E.", json_schema_extra=unit("N/m^2")
    )
    elements: int = Field(
        ge=1,
        le=MAX_ELEMENTS,
        description="Number of Euler-Bernoulli finite elements of the design mesh.",
        json_schema_extra=unit("-"),
    )
    mesh: Literal["uniform", "conforming"] = Field(
        default="uniform",
        description=(
            "'uniform': equal elements (patch edges split the integration only); "
            "'conforming': a node at every patch edge."
        ),
        json_schema_extra=unit("-"),
    )
    patches: Patches = Field(description="The actuator and sensor wafers.")


class Table3(StudyModel):
    """The paper's printed modal results, kept only for comparison."""

    bare_rad_s: Floats = Field(
        description="Natural frequencies of the bare beam, as printed.",
        json_schema_extra=unit("rad/s"),
    )
    bare_hz: Floats = Field(
        description="Natural frequencies of the bare beam, as printed.",
        json_schema_extra=unit("Hz"),
    )
    with_patches_rad_s: Floats = Field(
        description="Natural frequencies with the patches bonded, as printed.",
        json_schema_extra=unit("rad/s"),
    )
    with_patches_hz: Floats = Field(
        description="Natural frequencies with the patches bonded, as printed.",
        json_schema_extra=unit("Hz"),
    )
    measured_fundamental_hz: float = Field(
        gt=0, description="The measured first natural frequency.", json_schema_extra=unit("Hz")
    )


class PaperReference(StudyModel):
    """Numbers the paper prints, used only to compare against."""

    table3: Table3 = Field(description="Table III: the printed natural frequencies.")


CALIBRATION_PARAMETERS = (
    "beam.thickness",
    "beam.youngs_modulus",
    "beam.length",
    "beam.density",
    "beam.patches.actuator.thickness",
)


class Calibration(StudyModel):
    """Whether to fit one beam parameter so that the modes match a printed target."""

    mode: Literal["as_given", "calibrated"] = Field(
        default="as_given",
        description="'as_given': Tables I and II as printed; 'calibrated': fit `parameter`.",
        json_schema_extra=unit("-"),
    )
    parameter: Literal[
        "beam.thickness",
        "beam.youngs_modulus",
        "beam.length",
        "beam.density",
        "beam.patches.actuator.thickness",
    ] = Field(
        default="beam.thickness",
        description="The study field that calibration adjusts.",
        json_schema_extra=unit("-"),
    )
    target: Literal["table3_bare", "table3_with_patches", "measured_fundamental"] = Field(
        default="table3_bare",
        description="The frequencies calibration fits.",
        json_schema_extra=unit("-"),
    )
    modes: int = Field(
        default=3,
        ge=1,
        le=3,
        description="How many of the target's modes the fit uses.",
        json_schema_extra=unit("-"),
    )
