"""Fit one physical parameter to target natural frequencies (Table III or the measured 1.6 Hz).

Least squares on the relative frequency errors, in :math:`x = \\log(p/p_0)` (which keeps the
parameter positive), by ``scipy.optimize.least_squares`` (trust-region reflective, bounded to a
factor 1000 either way) with the AD Jacobian of
:func:`~workbench.beam.sensitivity.frequency_sensitivity`:

.. math::

    r_i(x) = \\frac{\\omega_i(p_0 e^x)}{\\omega_i^\\ast} - 1, \\qquad
    \\frac{\\partial r_i}{\\partial x} = \\frac{p}{\\omega_i^\\ast}
    \\frac{\\partial \\omega_i}{\\partial p}.

Targets use Table III's rad/s column: it is self-consistent except that the printed bare
second mode, 9.5286 Hz, is not 60.085 rad/s (that is 9.563 Hz).

On the bare beam the thickness, modulus, length and density only scale the frequencies, exactly
and on any uniform mesh: :math:`\\omega_i \\propto T E^{1/2} \\rho^{-1/2} L^{-2}` (:data:`SCALING`).
With :math:`q_i = \\omega_i(p_0)/\\omega_i^\\ast` the least-squares scale is then closed form,

.. math::

    s^\\ast = \\frac{\\sum_i q_i}{\\sum_i q_i^2}, \\qquad p = p_0\\,(s^\\ast)^{1/k},

one modal analysis instead of an iteration (``method="auto"``; ``"least_squares"`` iterates).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from workbench.beam.fem import BeamModel
from workbench.beam.modal import modal_analysis
from workbench.beam.sensitivity import frequency_sensitivity
from workbench.errors import ParameterError
from workbench.study.model import CALIBRATION_PARAMETERS, Study, with_overrides

TARGETS = ("table3_bare", "table3_with_patches", "measured_fundamental")
METHODS = ("auto", "least_squares")
#: Bare-beam frequencies scale as p^k in these parameters (exactly, on any uniform mesh).
SCALING = {
    "beam.thickness": 1.0,
    "beam.youngs_modulus": 0.5,
    "beam.length": -2.0,
    "beam.density": -0.5,
}
#: The fit searches the parameter within a factor exp(BOUND) = 1000 of its given value.
BOUND = math.log(1000.0)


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
    at_bound: bool
    method: str = "least_squares"

    def to_dict(self) -> dict[str, Any]:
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


_FITS: dict[tuple[str, str, str, int, int, bool], Fit] = {}


def calibrate(
    study: Study,
    *,
    parameter: str | None = None,
    target: str | None = None,
    modes: int | None = None,
    max_iterations: int = 50,
    method: str = "auto",
) -> Fit:
    """Fit one parameter so that the first natural frequencies meet a target, least squares.

    Parameters
    ----------
    study
        The study; its values are the starting point.
    parameter
        Dotted path from :data:`~workbench.study.model.CALIBRATION_PARAMETERS`
        (default ``calibration.parameter``).
    target
        ``table3_bare``, ``table3_with_patches`` (Table III's rad/s) or ``measured_fundamental``
        (1.6 Hz, one mode, with patches); default ``calibration.target``.
    modes
        How many of the first modes to fit (default ``calibration.modes``; 1 for the measured).
    max_iterations
        Budget of residual evaluations.
    method
        ``auto`` (the closed-form scale of :data:`SCALING` where it is exact, else least
        squares) or ``least_squares``.

    Returns
    -------
    Fit
        Fitted value, ratio to the given one, frequencies before and after, residuals,
        iterations (Jacobian evaluations), whether it converged and whether it sits on the
        search bound.

    Raises
    ------
    ParameterError
        For an unknown parameter or target, or a parameter the target does not depend on.
    """
    cal = study.calibration
    parameter = cal.parameter if parameter is None else parameter
    target = cal.target if target is None else target
    modes = cal.modes if modes is None else modes
    if parameter not in CALIBRATION_PARAMETERS:
        raise ParameterError(
            f"calibration.parameter must be one of {', '.join(CALIBRATION_PARAMETERS)}, "
            f"got {parameter!r}"
        )
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    with_patches, goal = targets(study, target, modes)
    modes = len(goal)
    closed = method == "auto" and not with_patches and parameter in SCALING
    key = (study.hash, parameter, target, modes, max_iterations, closed)
    if key in _FITS:
        return _FITS[key]
    model = BeamModel.from_study(study, with_patches=with_patches)
    p0 = model.value(parameter)
    if closed:
        _FITS[key] = _scaling_fit(model, parameter, target, goal)
        return _FITS[key]

    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def evaluate(x: float) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies and the Jacobian of the residuals in x = log(p / p0), from AD."""
        if x not in cache:
            value = p0 * math.exp(x)
            w, dw = frequency_sensitivity(model.with_value(parameter, value), modes, [parameter])
            cache.clear()
            cache[x] = (w, (value * dw[:, 0] / goal)[:, None])
        return cache[x]

    w_initial, J0 = evaluate(0.0)
    if not float(np.sum(J0**2)) > 0:
        raise ParameterError(
            f"calibration.parameter must change the target frequencies, got {parameter!r} "
            f"which has no effect on {target!r}"
        )
    solution = least_squares(
        lambda x: evaluate(float(x[0]))[0] / goal - 1.0,
        x0=[0.0],
        jac=lambda x: evaluate(float(x[0]))[1],
        bounds=([-BOUND], [BOUND]),
        method="trf",
        x_scale=1.0,
        xtol=1e-12,
        ftol=None,  # stop on the step or the gradient: the cost is flat at the optimum
        gtol=1e-12,
        max_nfev=max_iterations,
    )
    x = float(solution.x[0])
    # one Gauss-Newton polish: the trust region stalls on round-off where the cost is flat
    w, J = evaluate(x)
    r = w / goal - 1.0
    x_gn = min(BOUND, max(-BOUND, x - float(J[:, 0] @ r) / float(J[:, 0] @ J[:, 0])))
    w_gn, J_gn = evaluate(x_gn)
    r_gn = w_gn / goal - 1.0
    if abs(float(J_gn[:, 0] @ r_gn)) < abs(float(J[:, 0] @ r)):
        x, w, r = x_gn, w_gn, r_gn
    value = p0 * math.exp(x)
    converged = bool(solution.status > 0)
    iterations = int(solution.njev or solution.nfev)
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
        at_bound=bool(abs(x) >= BOUND * (1 - 1e-9)),
    )
    _FITS[key] = fit
    return fit


def _scaling_fit(model: BeamModel, parameter: str, target: str, goal: np.ndarray) -> Fit:
    """The closed-form least-squares fit of a pure scaling parameter (module docstring)."""
    p0 = model.value(parameter)
    k = SCALING[parameter]
    w0 = modal_analysis(model, len(goal)).omegas
    q = w0 / goal
    scale = float(q.sum() / (q**2).sum())
    x = min(BOUND, max(-BOUND, math.log(scale) / k))  # x = log(p / p0), as the iteration's
    w = w0 * math.exp(k * x)
    r = w / goal - 1.0
    return Fit(
        parameter=parameter,
        target=target,
        modes=len(goal),
        initial=p0,
        fitted=p0 * math.exp(x),
        ratio=math.exp(x),
        target_rad_s=tuple(float(v) for v in goal),
        initial_rad_s=tuple(float(v) for v in w0),
        fitted_rad_s=tuple(float(v) for v in w),
        relative_residuals=tuple(float(v) for v in r),
        residual_rms=float(np.sqrt(np.mean(r**2))),
        iterations=0,
        converged=True,
        at_bound=bool(abs(x) >= BOUND * (1 - 1e-9)),
        method="closed_form",
    )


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
