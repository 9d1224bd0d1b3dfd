"""Study sections of ``workbench design``: ``[design]`` (which parameters may change, the
objective and constraints) and ``[uncertainty]`` (the plant box the design must cover).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator

from workbench.study.fields import Pair, StudyModel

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

    objective: Literal["certified_peak", "control_rms"] = "certified_peak"
    ranges: dict[DesignParameter, Pair] = Field(default_factory=dict)
    kyp_margin_min: float = Field(default=1e-3, gt=0)  # strict KYP margin t (normalised LMI)
    control_peak_v: float = Field(default=10.0, gt=0)  # V, largest |u| in Figs 2-6
    budget: int = Field(default=48, ge=8, strict=True)  # candidate evaluations of the search
    seed: int = Field(default=0, ge=0, strict=True)
    redesign: str | None = None  # a committed redesign's study file, relative to studies/
    result: str | None = None  # its design result (JSON), relative to studies/

    @field_validator("ranges")
    @classmethod
    def _ranges(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, pair in v.items():
            _check_range(f"design.ranges.{name}", pair)
        return v


class Uncertainty(StudyModel):
    """Plant uncertainty: factors on the design plant's first mode (frequency, damping, k_p)."""

    omega_scale: Pair = (0.8, 1.2)
    zeta_scale: Pair = (0.8, 1.2)
    kp_scale: Pair = (0.8, 1.2)

    @field_validator("omega_scale", "zeta_scale", "kp_scale")
    @classmethod
    def _scales(cls, v: tuple[float, float], info: Any) -> tuple[float, float]:
        _check_range(f"uncertainty.{info.field_name}", v)
        return v
