"""Study sections of what is run: ``[simulation]``, the scenarios (excitation, noise,
reference), the ``[worstcase]`` search and the ``[[sweeps]]``.
"""

from __future__ import annotations

from math import inf
from typing import Any, Literal

from pydantic import Field, field_validator
from pydantic_core import PydanticCustomError

from workbench.runtime.limits import MAX_BUDGET, MAX_STARTS, MAX_SWEEP_VALUES
from workbench.study.fields import Floats, StudyModel, unit


def _f(description: str, symbol: str, **limits: Any) -> Any:
    """A documented field: *description*, unit *symbol* and pydantic's other arguments."""
    return Field(description=description, json_schema_extra=unit(symbol), **limits)


class Simulation(StudyModel):
    """How scenarios are integrated."""

    dt: float = _f("Integration step.", "s", gt=0)
    output_dt: float = _f("Output sample time (a multiple of dt).", "s", gt=0)
    method: Literal["rk4", "cvodes"] = _f(
        "Integrator: fixed-step RK4 or CasADi's CVODES.", "-", default="rk4"
    )
    jit: bool = _f("Compile the closed loop to C (cached) before integrating.", "-", default=True)
    divergence_threshold: float = _f(
        "A state beyond this magnitude stops the run as diverged.", "-", default=1e8, gt=0
    )


class Excitation(StudyModel):
    """The known input added at the actuator (it enters with u, eq 11)."""

    kind: Literal["none", "natural", "sine", "chirp"] = _f(
        "'none'; 'natural': a sine at a natural frequency; 'sine'; 'chirp': linear sweep.", "-"
    )
    amplitude: float = _f("Amplitude at the actuator input.", "V", default=0.0)
    start: float = _f("When the excitation starts.", "s", default=0.0, ge=0)
    stop: float = _f("When the excitation stops.", "s", default=0.0, ge=0)
    mode: int = _f("'natural': which natural frequency (1 = first).", "-", default=1, ge=1)
    frequency_hz: float = _f("'sine': its frequency.", "Hz", default=1.0, gt=0)
    f0_hz: float = _f("'chirp': start frequency.", "Hz", default=0.1, gt=0)
    f1_hz: float = _f("'chirp': end frequency.", "Hz", default=4.0, gt=0)


class Noise(StudyModel):
    """Simulink band-limited white noise: variance = power / sample_time, held, seeded."""

    power: float = _f("Noise power (Simulink's 'noise power').", "V^2 s", gt=0)
    sample_time: float = _f("Hold time of each noise sample.", "s", gt=0)
    seed: int = _f("Seed of the noise sequence.", "-", default=0, ge=0)


class Reference(StudyModel):
    """The reference signal r the output should track (zero for vibration suppression)."""

    kind: Literal["zero", "step", "sine"] = _f("Shape of the reference.", "-", default="zero")
    amplitude: float = _f("Amplitude of the reference.", "V", default=0.0)
    frequency_hz: float = _f("'sine': its frequency.", "Hz", default=1.0, gt=0)


class Scenario(StudyModel):
    """One simulated experiment (the paper's Figs 2-6 are scenarios)."""

    description: str = _f("What the scenario shows.", "-", default="")
    duration: float = _f("Simulated time.", "s", gt=0)
    control_on: float = _f("When the controllers switch on (before: open loop).", "s", ge=0)
    plant: Literal["design", "truth"] = _f(
        "The plant simulated: the design model or the truth model.", "-", default="design"
    )
    eta: float | None = _f("SMC gain of this scenario; absent: smc.eta.", "V", default=None, ge=0)
    excitation: Excitation = Field(description="The known excitation at the actuator.")
    noise: Noise | None = Field(default=None, description="Band-limited white noise; absent: none.")
    reference: Reference = Field(default=Reference(), description="The reference signal.")


#: The dbar values of the report's certified-region figure (the found worst and the certified
#: bound of every controller against dbar).
REGION_DBARS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0)


class WorstCase(StudyModel):
    """The worst-case disturbance search and its certified bound."""

    dbar: float = _f("Disturbance bound: |d(t)| <= dbar (eq 12).", "V", gt=0)
    horizon: float = _f("Time horizon T of the search.", "s", gt=0)
    grid: float | Literal["auto"] = _f(
        "Step of the piecewise-constant disturbance; 'auto': from the loop's fastest dynamics.",
        "s",
        default="auto",
    )
    plant: Literal["design", "truth"] = _f(
        "The plant the disturbance acts on.", "-", default="design"
    )
    window_start: float = _f("Objectives look at [window_start, T].", "s", default=0.0, ge=0)
    rate_bound: float | None = _f(
        "Optional bound on |dd/dt|; absent: none.", "V/s", default=None, gt=0
    )
    energy_bound: float | None = _f(
        "Optional bound on the integral of d^2; absent: none.", "V^2 s", default=None, gt=0
    )
    starts: int = _f("Starts of the local search.", "-", default=3, ge=1, le=MAX_STARTS)
    budget: int = _f("Simulations the search may spend.", "-", default=200, ge=1, le=MAX_BUDGET)
    drift_bound: float = _f(
        "||theta(T) - theta*|| beyond this counts as parameter drift.", "-", default=1.0, gt=0
    )
    region_certified: Floats = _f(
        "The dbar values of the certified-region figure at which the adaptive loops are "
        "certified afresh (each costs 10-40 s on a first run; the others are marked "
        "skipped), among " + ", ".join(f"{v:g}" for v in REGION_DBARS) + ".",
        "V",
        default=(1.0, 2.0),
        max_length=len(REGION_DBARS),
    )

    @field_validator("grid", mode="before")
    @classmethod
    def _grid(cls, value: Any) -> Any:
        ok = value == "auto" or (
            isinstance(value, int | float) and not isinstance(value, bool) and 0 < value < inf
        )
        if not ok:
            raise PydanticCustomError("grid", "must be 'auto' or a number > 0")
        return value

    @field_validator("region_certified")
    @classmethod
    def _region_certified(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if any(v not in REGION_DBARS for v in value) or len(set(value)) != len(value):
            raise PydanticCustomError(
                "region_certified",
                "must be distinct values among " + ", ".join(f"{v:g}" for v in REGION_DBARS),
            )
        return tuple(sorted(value))


class Sweep(StudyModel):
    """A parameter sweep shown in the report: one scenario over a list of values."""

    param: str = _f("Dotted study path of the swept field, e.g. scenarios.fig4.eta.", "-")
    values: Floats = _f(
        "The values it takes (in the field's own unit).",
        "-",
        min_length=1,
        max_length=MAX_SWEEP_VALUES,
    )
    scenario: str = _f("The scenario run at every value.", "-")
