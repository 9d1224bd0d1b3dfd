"""Fit one physical parameter to target natural frequencies (Table III or the measured 1.6 Hz).

Least squares on the relative frequency errors, in the logarithm of the parameter (which keeps
it positive), by Gauss-Newton with the AD Jacobian of
:func:`~workbench.beam.modal.frequency_sensitivity`:

.. math::

    r_i(p) = \\frac{\\omega_i(p)}{\\omega_i^\\ast} - 1, \\qquad
    \\delta = -\\frac{J^T r}{J^T J}, \\quad J_i = \\frac{p}{\\omega_i^\\ast}
    \\frac{\\partial \\omega_i}{\\partial p}, \\qquad p \\leftarrow p\\, e^{\\delta}.

Targets use Table III's rad/s column: it is self-consistent except that the printed bare
second mode, 9.5286 Hz, is not 60.085 rad/s (that is 9.563 Hz).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from workbench.beam.fem import BeamModel
from workbench.beam.modal import frequency_sensitivity
from workbench.errors import ParameterError
from workbench.study import CALIBRATION_PARAMETERS, Study, with_overrides

TARGETS = ("table3_bare", "table3_with_patches", "measured_fundamental")


@dataclass(frozen=True)
class Fit:
    """Outcome of one calibration: the fitted value and how well it meets the targets."""

    parameter: str
    target: str
    modes: int
    initial: float
    fitted: float
    ratio: float
    target_rad_s: tuple[float, ...]
    initial_rad_s: tuple[float, ...]
    fitted_rad_s: tuple[float, ...]
    relative_residuals: tuple[float, ...]
    residual_rms: float
    iterations: int
    converged: bool

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def targets(study: Study, target: str, modes: int) -> tuple[bool, np.ndarray]:
    """``(with_patches, target rad/s)`` of a calibration target."""
    t3 = study.paper.table3
    if target == "table3_bare":
        return False, np.array(t3.bare_rad_s[:modes])
    if target == "table3_with_patches":
        return True, np.array(t3.with_patches_rad_s[:modes])
    if target == "measured_fundamental":
        return True, np.array([2 * math.pi * t3.measured_fundamental_hz])
    raise ParameterError(f"calibration.target must be one of {', '.join(TARGETS)}, got {target!r}")


_FITS: dict[tuple[str, str, str, int, int], Fit] = {}


def calibrate(
    study: Study,
    *,
    parameter: str | None = None,
    target: str | None = None,
    modes: int | None = None,
    max_iterations: int = 50,
) -> Fit:
    """Fit *parameter* (default ``calibration.parameter``) so the first modes meet *target*."""
    cal = study.calibration
    parameter = cal.parameter if parameter is None else parameter
    target = cal.target if target is None else target
    modes = cal.modes if modes is None else modes
    if parameter not in CALIBRATION_PARAMETERS:
        raise ParameterError(
            f"calibration.parameter must be one of {', '.join(CALIBRATION_PARAMETERS)}, "
            f"got {parameter!r}"
        )
    with_patches, goal = targets(study, target, modes)
    modes = len(goal)
    key = (study.hash, parameter, target, modes, max_iterations)
    if key in _FITS:
        return _FITS[key]
    model = BeamModel.from_study(study, with_patches=with_patches)
    p0 = model.value(parameter)

    def evaluate(value: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, dw = frequency_sensitivity(model.with_value(parameter, value), modes, [parameter])
        return w, w / goal - 1.0, value * dw[:, 0] / goal

    value = p0
    w, r, J = evaluate(value)
    w_initial = w
    if not float(J @ J) > 0:
        raise ParameterError(
            f"calibration.parameter must change the target frequencies, got {parameter!r} "
            f"which has no effect on {target!r}"
        )
    converged, iterations = False, 0
    while iterations < max_iterations:
        if not float(J @ J) > 1e-24:  # the frequencies stopped depending on the parameter
            break
        # Gauss-Newton step in log(p), at most a factor e per iteration
        delta = max(-1.0, min(1.0, -float(J @ r) / float(J @ J)))
        if abs(delta) < 1e-9:  # relative change of the parameter: stationary
            converged = True
            break
        iterations += 1
        step = 1.0
        while True:
            trial = value * math.exp(step * delta)
            w_t, r_t, J_t = evaluate(trial)
            if float(r_t @ r_t) <= float(r @ r) * (1 + 1e-12):  # no worse, up to round-off
                break
            step /= 2
            if step < 1e-8:  # no descent along the Gauss-Newton direction
                break
        if step < 1e-8:
            converged = abs(delta) < 1e-6
            break
        value, w, r, J = trial, w_t, r_t, J_t
    fit = Fit(
        parameter=parameter,
        target=target,
        modes=modes,
        initial=p0,
        fitted=value,
        ratio=value / p0,
        target_rad_s=tuple(float(v) for v in goal),
        initial_rad_s=tuple(float(v) for v in w_initial),
        fitted_rad_s=tuple(float(v) for v in w),
        relative_residuals=tuple(float(v) for v in r),
        residual_rms=float(np.sqrt(np.mean(r**2))),
        iterations=iterations,
        converged=converged,
    )
    _FITS[key] = fit
    return fit


def effective_study(study: Study) -> Study:
    """The study itself (``as_given``) or with the calibrated parameter (``calibrated``)."""
    if study.calibration.mode == "as_given":
        return study
    fit = calibrate(study)
    return with_overrides(study, {fit.parameter: fit.fitted})


def single_parameter_fits(study: Study, target: str = "table3_bare") -> dict[str, Fit]:
    """For each beam parameter alone, the value that best reproduces *target* (all 3 modes)."""
    names = [n for n in CALIBRATION_PARAMETERS if n.startswith("beam.") and n.count(".") == 1]
    if target != "table3_bare":
        names = list(CALIBRATION_PARAMETERS)
    return {name: calibrate(study, parameter=name, target=target, modes=3) for name in names}
