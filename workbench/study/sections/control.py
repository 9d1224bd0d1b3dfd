"""Study sections of the plant model and the controllers: ``[plant]`` (modes, damping, output,
optional user matrices), ``[mrac]`` and ``[smc]``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field

from workbench.runtime.limits import MAX_MODES
from workbench.study.fields import Floats, StudyModel, list_to_tuple, unit


class StateSpaceData(StudyModel):
    """A user's own plant: x' = A x + B u + B_d d, y = C x, tip = C_tip x (D = 0)."""

    A: Annotated[tuple[Floats, ...], BeforeValidator(list_to_tuple)] = Field(
        min_length=1,
        max_length=2 * MAX_MODES,
        description="State matrix, n x n, row by row.",
        json_schema_extra=unit("-"),
    )
    B: Floats = Field(
        min_length=1, description="Input matrix: n entries (a column).", json_schema_extra=unit("-")
    )
    C: Floats = Field(
        min_length=1, description="Output matrix: n entries (a row).", json_schema_extra=unit("-")
    )
    B_d: Floats | None = Field(
        default=None,
        description="Disturbance input matrix; absent: B (d enters with u, eq 11).",
        json_schema_extra=unit("-"),
    )
    C_tip: Floats | None = Field(
        default=None,
        description="Tip-displacement output matrix; absent: C (the tip repeats y).",
        json_schema_extra=unit("-"),
    )


class PlantOptions(StudyModel):
    """The plant models built from the beam: how many modes, damping, output, truth mesh."""

    design_modes: int = Field(
        default=1,
        ge=1,
        le=MAX_MODES,
        description="Modes of the design plant (the controller's model; the paper's n = 2 is one).",
        json_schema_extra=unit("-"),
    )
    truth_modes: int = Field(
        default=3,
        ge=1,
        le=MAX_MODES,
        description="Modes of the truth plant (the beam the controller really acts on).",
        json_schema_extra=unit("-"),
    )
    damping_ratio: float = Field(
        default=0.01,
        ge=0,
        lt=1,
        description="Modal damping ratio of every mode.",
        json_schema_extra=unit("-"),
    )
    output: Literal["sensor_voltage", "tip_displacement"] = Field(
        default="sensor_voltage",
        description="The measured output y the controller sees.",
        json_schema_extra=unit("-"),
    )
    truth_mesh: Literal["converged", "study"] = Field(
        default="converged",
        description=(
            "'converged': conforming meshes refined until the first modes settle; "
            "'study': the truth plant on beam.elements."
        ),
        json_schema_extra=unit("-"),
    )
    truth_tolerance: float = Field(
        default=1e-3,
        ge=1e-6,
        lt=0.1,
        description="Relative change of the modes between two meshes that counts as converged.",
        json_schema_extra=unit("-"),
    )
    design: StateSpaceData | None = Field(
        default=None, description="The design plant from matrices, instead of the beam."
    )
    truth: StateSpaceData | None = Field(
        default=None, description="The truth plant from matrices, instead of the beam."
    )


class Mrac(StudyModel):
    """Section III/V controller: eqs 15-17, 30-31 with eq 36's choices."""

    lambda_den: Floats = Field(
        description="Lambda(s): monic, Hurwitz, degree n - 1 (coefficients, highest power first).",
        json_schema_extra=unit("-"),
    )
    p0: float = Field(
        gt=0, description="Pole of the filter 1/(s + p0).", json_schema_extra=unit("1/s")
    )
    theta0: Floats = Field(
        description="Initial adaptive parameter vector theta(0).", json_schema_extra=unit("-")
    )
    gamma: Floats = Field(
        description="Diagonal of the adaptation gain Gamma (positive).", json_schema_extra=unit("-")
    )
    reference_num: Floats = Field(
        description="Numerator of the reference model W_m(s), highest power first.",
        json_schema_extra=unit("-"),
    )
    reference_den: Floats = Field(
        description="Denominator of W_m(s): monic, Hurwitz, highest power first.",
        json_schema_extra=unit("-"),
    )
    filter_input: Literal["u_p", "u"] = Field(
        default="u_p",
        description="What drives the w1 filter: the adaptive part u_p (eq 15) or the whole u.",
        json_schema_extra=unit("-"),
    )
    filters_before_on: bool = Field(
        default=True,
        description="Whether the filters w1, w2, phi run before control switches on.",
        json_schema_extra=unit("-"),
    )


class Smc(StudyModel):
    """Section IV smooth sliding-mode compensator u_s = -eta tanh(a s), s = de1/dt + lam e1."""

    lam: float = Field(
        gt=0,
        description="Slope lam of the sliding surface s = de1/dt + lam e1.",
        json_schema_extra=unit("1/s"),
    )
    eta: float = Field(ge=0, description="SMC gain eta.", json_schema_extra=unit("V"))
    a: float = Field(
        gt=0,
        description="Slope a of tanh(a s) (in the inverse unit of the sliding variable s).",
        json_schema_extra=unit("-"),
    )
    derivative: Literal["ideal", "filtered"] = Field(
        default="ideal",
        description="de1/dt from the model state ('ideal') or a filtered differentiator.",
        json_schema_extra=unit("-"),
    )
    derivative_tau: float = Field(
        default=0.01,
        gt=0,
        description="Time constant of the filtered differentiator.",
        json_schema_extra=unit("s"),
    )
