"""Study sections of ``workbench design``: ``[design]`` (which parameters may change, the
objective and constraints) and ``[uncertainty]`` (the plant box the design must cover).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator

from workbench.study.fields import Pair, StudyModel, unit

DESIGN_PARAMETERS = ("p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale")
DesignParameter = Literal[
    "p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale"
]


def _check_range(name: str, value: tuple[float, float]) -> None:
    lo, hi = value
    if not 0 < lo <= hi:
        raise ValueError(f"{name} must be [low, high] with 0 < low <= high, got [{lo}, {hi}]")


class Design(StudyModel):
    """``workbench design``: which parameters may change, the objective, the constraints.

    ``ranges`` maps a design parameter to ``[low, high]`` (absent: kept at the study's value).
    ``p0``: the filter pole; ``zeta_m``, ``omega_m``: the reference model
    ``k_m / (s^2 + 2 zeta_m omega_m s + omega_m^2)``; ``lam``, ``eta``, ``a``: the SMC (``eta``
    also replaces every scenario's own ``eta``); ``gamma_scale`` and ``theta0_scale`` multiply
    the study's ``mrac.gamma`` and ``mrac.theta0``.
    """

    objective: Literal["certified_peak", "control_rms"] = Field(
        default="certified_peak",
        description="What the search minimises: the certified worst-case peak or the control RMS.",
        json_schema_extra=unit("-"),
    )
    ranges: dict[DesignParameter, Pair] = Field(
        default_factory=dict,
        description=(
            "Design parameter -> [low, high] it may take (absent: kept at the study's value); "
            "the parameters are " + ", ".join(DESIGN_PARAMETERS) + "."
        ),
        json_schema_extra=unit("per parameter"),
    )
    kyp_margin_min: float = Field(
        default=1e-3,
        gt=0,
        description="Smallest strict KYP margin t (normalised LMI) a design must have.",
        json_schema_extra=unit("-"),
    )
    control_peak_v: float = Field(
        default=10.0,
        gt=0,
        description="Largest |u| allowed in the paper's scenarios (Figs 2-6).",
        json_schema_extra=unit("V"),
    )
    budget: int = Field(
        default=48,
        ge=8,
        strict=True,
        description="Candidate designs the search evaluates.",
        json_schema_extra=unit("-"),
    )
    seed: int = Field(
        default=0, ge=0, strict=True, description="Seed of the search.", json_schema_extra=unit("-")
    )
    redesign: str | None = Field(
        default=None,
        description="A committed redesign's study file, relative to studies/.",
        json_schema_extra=unit("-"),
    )
    result: str | None = Field(
        default=None,
        description="That redesign's design result (JSON), relative to studies/.",
        json_schema_extra=unit("-"),
    )

    @field_validator("ranges")
    @classmethod
    def _ranges(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, pair in v.items():
            _check_range(f"design.ranges.{name}", pair)
        return v


class Uncertainty(StudyModel):
    """Plant uncertainty: factors on the design plant's first mode (frequency, damping, k_p)."""

    omega_scale: Pair = Field(
        default=(0.8, 1.2),
        description="[low, high] factor on the first natural frequency.",
        json_schema_extra=unit("-"),
    )
    zeta_scale: Pair = Field(
        default=(0.8, 1.2),
        description="[low, high] factor on the first mode's damping ratio.",
        json_schema_extra=unit("-"),
    )
    kp_scale: Pair = Field(
        default=(0.8, 1.2),
        description="[low, high] factor on the high-frequency gain k_p (the actuator gain).",
        json_schema_extra=unit("-"),
    )

    @field_validator("omega_scale", "zeta_scale", "kp_scale")
    @classmethod
    def _scales(cls, v: tuple[float, float], info: Any) -> tuple[float, float]:
        _check_range(f"uncertainty.{info.field_name}", v)
        return v
