"""The design space: named parameters, their ranges and how they map onto a study.

A design point is a dict ``{name: value}`` over :data:`workbench.study.model.DESIGN_PARAMETERS`:

``p0``            ``mrac.p0``
``zeta_m``        reference model damping, ``mrac.reference_den = [1, 2 zeta_m omega_m, omega_m^2]``
``omega_m``       reference model natural frequency (rad/s), same
``lam``, ``a``    ``smc.lam``, ``smc.a``
``eta``           ``smc.eta`` and every scenario's own ``eta`` (the figures show the design)
``gamma_scale``   ``mrac.gamma`` = factor x the input study's ``mrac.gamma``
``theta0_scale``  ``mrac.theta0`` = factor x the input study's ``mrac.theta0``

Parameters without a range in ``design.ranges`` keep the input study's value.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.study.model import DESIGN_PARAMETERS, Study, with_overrides


def current(study: Study) -> dict[str, float]:
    """The design point of *study* itself (scales are 1 by definition)."""
    m, s = study.mrac, study.smc
    if len(m.reference_den) != 3:
        raise ParameterError(
            "mrac.reference_den must be s^2 + b1 s + b0 for workbench design, "
            f"got {list(m.reference_den)}"
        )
    b1, b0 = float(m.reference_den[1]), float(m.reference_den[2])
    w = math.sqrt(b0)
    return {
        "p0": float(m.p0),
        "zeta_m": b1 / (2 * w),
        "omega_m": w,
        "lam": float(s.lam),
        "eta": float(s.eta),
        "a": float(s.a),
        "gamma_scale": 1.0,
        "theta0_scale": 1.0,
    }


def free(study: Study) -> list[str]:
    """Names of the parameters the search may change (a range with low < high), in order."""
    ranges: dict[str, tuple[float, float]] = {str(k): v for k, v in study.design.ranges.items()}
    return [p for p in DESIGN_PARAMETERS if p in ranges and ranges[p][0] < ranges[p][1]]


def bounds(study: Study) -> list[tuple[float, float]]:
    """``(low, high)`` of each :func:`free` parameter."""
    ranges: dict[str, tuple[float, float]] = {str(k): v for k, v in study.design.ranges.items()}
    return [(float(ranges[p][0]), float(ranges[p][1])) for p in free(study)]


SIGNIFICANT = 4  # digits kept of a searched value, so that the written study is what was judged


def rounded(value: float) -> float:
    """*value* to :data:`SIGNIFICANT` significant digits."""
    return float(f"{value:.{SIGNIFICANT}g}")


def point(study: Study, x: Any) -> dict[str, float]:
    """The full design point for the search vector *x* (over :func:`free`), rounded."""
    out = current(study)
    for name, (lo, hi) in study.design.ranges.items():
        if lo == hi:
            out[name] = float(lo)
    for key, value in zip(free(study), np.asarray(x, float).ravel(), strict=True):
        out[key] = rounded(float(value))
    return out


def overrides(study: Study, values: dict[str, float]) -> dict[str, Any]:
    """Dotted study paths and values that realise the design point *values*."""
    m = study.mrac
    w, z = values["omega_m"], values["zeta_m"]
    out: dict[str, Any] = {
        "mrac.p0": values["p0"],
        "mrac.reference_den": [1.0, 2 * z * w, w * w],
        "mrac.gamma": [values["gamma_scale"] * g for g in m.gamma],
        "mrac.theta0": [values["theta0_scale"] * t for t in m.theta0],
        "smc.lam": values["lam"],
        "smc.eta": values["eta"],
        "smc.a": values["a"],
    }
    for name, sc in study.scenarios.items():
        if sc.eta is not None:
            out[f"scenarios.{name}.eta"] = values["eta"]
    return out


def apply(study: Study, values: dict[str, float]) -> Study:
    """*study* with the design point *values* (re-validated)."""
    return with_overrides(study, overrides(study, values))
