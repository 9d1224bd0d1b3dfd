r"""The disturbance grid of a worst-case search: the user's, or one derived from the loop.

``worstcase.grid = "auto"`` (the default) derives the step :math:`\Delta` of the
piecewise-constant disturbance from the loop's fastest dynamics; a number is used as given.

On a linear loop (verified by :func:`~workbench.worstcase.linear.bounds.linearise`) the worst peak
is a bang-bang signal switching at the zero crossings of the impulse response :math:`h`
(:mod:`workbench.worstcase.linear.bounds`). On a grid, each switch lands up to :math:`\Delta/2` away
from its crossing; the loss there is about :math:`|h'|\,\delta^2`, which for an oscillation of
frequency :math:`\omega` is a fraction :math:`(\omega\Delta)^2/24` of the l1 norm on average and at
most :math:`(\omega\Delta)^2/8`. Bounding :math:`\omega` by the spectral radius
:math:`\omega_{\max} = \max|\lambda(A)|` of the loop and asking :math:`\omega_{\max}\Delta \le`
:data:`PHASE_PER_CELL` (0.08 rad) keeps the worst-case loss below 0.08 %, so the grid search reaches
at least 99.9 % of the continuous-time bound. The grid is ``simulation.dt / k`` with the smallest
integer :math:`k \ge 1` that satisfies the rule, and the search integrates with that step (never
coarser than ``simulation.dt``).

Nonlinear (adaptive, sliding-mode) loops have no such exact rule, and their search cost grows with
the number of disturbance values (every sign-of-gradient step and every L-BFGS vector has one
entry per cell). ``"auto"`` gives them the coarsest multiple of ``simulation.dt``, at most
:data:`NONLINEAR_GRID`, whose cell turns the fastest mode of the loop's linearisation at rest
(:math:`\omega_{\max}` of its Jacobian) by at most :data:`NONLINEAR_PHASE_PER_CELL` (0.15 rad, so
that the same switching argument loses at most 0.3 % of the peak), and never finer than
``simulation.dt``: the design plant's loops (:math:`\omega_{\max}` = 10.05 rad/s) keep 0.01 s
(0.10 rad per cell), the three-mode truth plant's (117.7 rad/s) get ``simulation.dt`` = 1 ms
(0.12 rad). On the truth plant the 0.01 s grid (1.2 rad per cell) had found 0.03855 as the
worst peak of mrac_smc and fixed_smc, the 1 ms grid finds 0.04012.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.runtime.limits import MAX_STEPS

AUTO = "auto"
PHASE_PER_CELL = 0.08  # rad of the fastest mode per grid cell
NONLINEAR_GRID = 0.01  # s, the coarsest grid of a nonlinear loop
NONLINEAR_PHASE_PER_CELL = 0.15  # rad of the fastest mode per grid cell, nonlinear loops


@dataclass(frozen=True)
class Grid:
    """A resolved grid: cell step ``grid``, integration step ``dt`` and how it was chosen.

    ``method`` is ``"user"`` (a number in the study), ``"fastest_dynamics"`` (linear loop,
    :data:`PHASE_PER_CELL`) or ``"nonlinear_default"`` (:data:`NONLINEAR_GRID` at most,
    :data:`NONLINEAR_PHASE_PER_CELL`); ``omega_max_rad_s`` is the spectral radius used by the
    rule (``None`` for a user grid, or when the linearisation could not be evaluated).
    """

    grid: float
    dt: float
    method: str
    omega_max_rad_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "grid_s": self.grid,
            "dt_s": self.dt,
            "grid_method": self.method,
            "omega_max_rad_s": self.omega_max_rad_s,
        }


def resolve_grid(setting: float | str, loop: Any, *, dt: float, horizon: float) -> Grid:
    """The grid of a search on *loop* for the study's ``worstcase.grid`` *setting*.

    Parameters
    ----------
    setting : float or "auto"
        ``worstcase.grid``.
    loop : ClosedLoop
        The loop searched (its right-hand side is linearised for ``"auto"``).
    dt : float
        ``simulation.dt``; a user grid must be a multiple of it (checked by
        :func:`~workbench.worstcase.problem.validate`).
    horizon : float
        ``T``; with ``"auto"`` it must be a multiple of ``dt``.
    """
    if setting != AUTO:
        if isinstance(setting, str) or not isinstance(setting, int | float):
            raise ParameterError(f"worstcase.grid must be 'auto' or a number > 0, got {setting!r}")
        return Grid(grid=float(setting), dt=dt, method="user")
    steps = horizon / dt
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise ParameterError(
            f"worstcase.horizon must be a multiple of simulation.dt = {dt} with "
            f"worstcase.grid = 'auto', got {horizon}"
        )
    from workbench.worstcase.linear.bounds import linearise

    lin = linearise(loop)
    if lin is None:
        omega_rest = fastest_rate_at_rest(loop)
        cells = max(1, round(NONLINEAR_GRID / dt))
        if omega_rest is not None and omega_rest > 0:
            fit = math.floor(NONLINEAR_PHASE_PER_CELL / (omega_rest * dt) + 1e-12)
            cells = max(1, min(cells, fit))
        while cells > 1 and round(steps) % cells:
            cells -= 1  # the grid must divide the horizon
        return Grid(grid=cells * dt, dt=dt, method="nonlinear_default", omega_max_rad_s=omega_rest)
    eig = np.linalg.eigvals(lin.A) if lin.A.size else np.zeros(0)
    omega = float(np.max(np.abs(eig))) if eig.size else 0.0
    k = max(1, math.ceil(omega * dt / PHASE_PER_CELL - 1e-12))
    step = dt / k
    if round(steps) * k > MAX_STEPS:
        raise ParameterError(
            f"worstcase.grid = 'auto' needs {round(steps) * k} cells of {step:.3g} s for this loop "
            f"(fastest pole {omega:.4g} rad/s), more than {MAX_STEPS}; set worstcase.grid to a "
            "number or shorten worstcase.horizon"
        )
    return Grid(grid=step, dt=step, method="fastest_dynamics", omega_max_rad_s=omega)


def fastest_rate_at_rest(loop: Any) -> float | None:
    """Spectral radius of the Jacobian of ``loop.rhs`` in the state at its rest state ``x0``
    (``d = 0``, ``r = 0``, control on): the fastest mode of the linearisation; None when the
    loop is not at rest there or cannot be differentiated."""
    import casadi as ca

    try:
        rhs = loop.rhs
        n = int(rhs.size1_in(0))
        x0 = np.asarray(loop.x0, float).ravel()
        x = ca.MX.sym("x", n)
        xdot = rhs(x=x, d=0.0, r=0.0, on=1.0)["xdot"]
        f = ca.Function("rest_jacobian", [x], [xdot, ca.jacobian(xdot, x)])
        f0, J = (np.array(v, float) for v in f(x0))
    except Exception:  # noqa: BLE001 - no linearisation: the coarsest grid
        return None
    if not np.all(np.isfinite(J)) or np.abs(f0).max(initial=0.0) > 1e-12:
        return None
    eig = np.linalg.eigvals(J) if J.size else np.zeros(0)
    return float(np.max(np.abs(eig))) if eig.size else 0.0
