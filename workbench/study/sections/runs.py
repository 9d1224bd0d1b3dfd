"""Study sections of what is run: ``[simulation]``, the scenarios (excitation, noise,
reference), the ``[worstcase]`` search and the ``[[sweeps]]``.
"""

from __future__ import annotations

from math import inf
from typing import Any, Literal

from pydantic import Field, field_validator
from pydantic_core import PydanticCustomError

from workbench.runtime.limits import MAX_BUDGET, MAX_STARTS, MAX_SWEEP_VALUES
from workbench.study.fields import Floats, StudyModel


class Simulation(StudyModel):
    dt: float = Field(gt=0)  # s, integration step
    output_dt: float = Field(gt=0)  # s, output sample time
    method: Literal["rk4", "cvodes"] = "rk4"
    jit: bool = True
    divergence_threshold: float = Field(default=1e8, gt=0)


class Excitation(StudyModel):
    kind: Literal["none", "natural", "sine", "chirp"]
    amplitude: float = 0.0  # V at the actuator input (enters with u, eq 11)
    start: float = Field(default=0.0, ge=0)  # s
    stop: float = Field(default=0.0, ge=0)  # s
    mode: int = Field(default=1, ge=1)  # "natural": which natural frequency
    frequency_hz: float = Field(default=1.0, gt=0)  # "sine"
    f0_hz: float = Field(default=0.1, gt=0)  # "chirp" start frequency
    f1_hz: float = Field(default=4.0, gt=0)  # "chirp" end frequency


class Noise(StudyModel):
    """Simulink band-limited white noise: variance = power / sample_time, held, seeded."""

    power: float = Field(gt=0)
    sample_time: float = Field(gt=0)
    seed: int = Field(default=0, ge=0)


class Reference(StudyModel):
    kind: Literal["zero", "step", "sine"] = "zero"
    amplitude: float = 0.0
    frequency_hz: float = Field(default=1.0, gt=0)


class Scenario(StudyModel):
    description: str = ""
    duration: float = Field(gt=0)  # s
    control_on: float = Field(ge=0)  # s
    plant: Literal["design", "truth"] = "design"
    eta: float | None = Field(default=None, ge=0)  # overrides smc.eta for this scenario
    excitation: Excitation
    noise: Noise | None = None
    reference: Reference = Reference()


class WorstCase(StudyModel):
    dbar: float = Field(gt=0)
    horizon: float = Field(gt=0)  # s
    # s, piecewise-constant disturbance step; "auto": from the loop (workbench.worstcase.grid)
    grid: float | Literal["auto"] = "auto"
    plant: Literal["design", "truth"] = "design"
    window_start: float = Field(default=0.0, ge=0)  # s, objectives look at [window_start, T]
    rate_bound: float | None = Field(default=None, gt=0)
    energy_bound: float | None = Field(default=None, gt=0)
    starts: int = Field(default=3, ge=1, le=MAX_STARTS)
    budget: int = Field(default=200, ge=1, le=MAX_BUDGET)
    drift_bound: float = Field(default=1.0, gt=0)

    @field_validator("grid", mode="before")
    @classmethod
    def _grid(cls, value: Any) -> Any:
        ok = value == "auto" or (
            isinstance(value, int | float) and not isinstance(value, bool) and 0 < value < inf
        )
        if not ok:
            raise PydanticCustomError("grid", "must be 'auto' or a number > 0")
        return value


class Sweep(StudyModel):
    param: str
    values: Floats = Field(min_length=1, max_length=MAX_SWEEP_VALUES)
    scenario: str
