"""Study sections of the plant model and the controllers: ``[plant]`` (modes, damping, output,
optional user matrices), ``[mrac]`` and ``[smc]``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field

from workbench.runtime.limits import MAX_MODES
from workbench.study.fields import Floats, StudyModel, list_to_tuple


class StateSpaceData(StudyModel):
    """A user's own plant: x' = A x + B u + B_d d, y = C x, tip = C_tip x (D = 0)."""

    A: Annotated[tuple[Floats, ...], BeforeValidator(list_to_tuple)] = Field(
        min_length=1, max_length=2 * MAX_MODES
    )  # n x n, row by row
    B: Floats = Field(min_length=1)  # n entries (a column)
    C: Floats = Field(min_length=1)  # n entries (a row)
    B_d: Floats | None = None  # default B: d enters with u (eq 11)
    C_tip: Floats | None = None  # default C: tip repeats y


class PlantOptions(StudyModel):
    design_modes: int = Field(default=1, ge=1, le=MAX_MODES)
    truth_modes: int = Field(default=3, ge=1, le=MAX_MODES)
    damping_ratio: float = Field(default=0.01, ge=0, lt=1)
    output: Literal["sensor_voltage", "tip_displacement"] = "sensor_voltage"
    # "converged": conforming mesh refined until the first modes settle; "study": beam.elements
    truth_mesh: Literal["converged", "study"] = "converged"
    truth_tolerance: float = Field(default=1e-3, ge=1e-6, lt=0.1)  # relative, between meshes
    design: StateSpaceData | None = None  # the design plant from matrices, not the beam
    truth: StateSpaceData | None = None  # the truth plant from matrices, not the beam


class Mrac(StudyModel):
    """Section III/V controller: eqs 15-17, 30-31 with eq 36's choices."""

    lambda_den: Floats  # Lambda(s), monic, Hurwitz, degree n - 1
    p0: float = Field(gt=0)  # filter 1/(s + p0)
    theta0: Floats
    gamma: Floats  # diagonal of Gamma, positive
    reference_num: Floats
    reference_den: Floats  # W_m(s) denominator, monic, Hurwitz
    filter_input: Literal["u_p", "u"] = "u_p"
    filters_before_on: bool = True


class Smc(StudyModel):
    """Section IV smooth sliding-mode compensator u_s = -eta tanh(a s), s = de1/dt + lam e1."""

    lam: float = Field(gt=0)
    eta: float = Field(ge=0)
    a: float = Field(gt=0)
    derivative: Literal["ideal", "filtered"] = "ideal"
    derivative_tau: float = Field(default=0.01, gt=0)  # s, time constant of the filtered one
