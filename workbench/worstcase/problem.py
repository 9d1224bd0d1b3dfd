r"""The worst-case disturbance problem: one object that every search method shares.

A disturbance :math:`d` enters with the control input (eq 11), is piecewise constant on a grid of
step :math:`\Delta` (``worstcase.grid``: a number, or ``"auto"`` for the step derived from the
loop by :func:`workbench.worstcase.grid.resolve_grid`) over the horizon :math:`T`, bounded by
:math:`|d_j| \le \bar d` (eq 12) and optionally by a rate bound
:math:`|d_{j+1} - d_j| \le \rho \Delta` and an energy bound :math:`\Delta \sum_j d_j^2 \le E`.
The closed loop starts at rest (``loop.x0``) with the control on and ``r = 0``.

Objectives (the value to *maximise*), all over the window :math:`[t_w, T]`:

``peak``    :math:`\max_k |y(t_k)|` on the simulator's output grid;
``energy``  :math:`\sum_k y(t_k)^2\, h` (rectangle rule, :math:`h` the integration step);
``final``   :math:`|y(T)|`;
``drift``   :math:`\|\theta(T) - \theta^*\|_2`, :math:`\theta^*` the matching parameters of the
            *design* plant (the values the adaptive law is meant to learn); or, with
            ``drift_from="theta0"``, :math:`\|\theta(T) - \theta(0)\|_2`.

Every simulation goes through the compiled fixed-step integrator
:func:`workbench.sim.integrators.rk4_simulator` of the
loop, the one the gradient method differentiates; the reported value of the best signal is
re-simulated by the adaptive integrator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, partial
from typing import Any

import casadi as ca
import numpy as np

from workbench.control.loop import ADAPTIVE_CONTROLLERS, CONTROLLERS
from workbench.errors import ParameterError, describe
from workbench.study.model import Study
from workbench.worstcase.grid import AUTO, resolve_grid
from workbench.worstcase.tracking import BudgetExhausted, SearchOutcome, Tracker  # noqa: F401

LINEAR_CONTROLLERS = ("open_loop", "fixed", "ideal")
OBJECTIVES = ("peak", "energy", "final", "drift")
METHODS = ("ocp", "global", "random")

Simulator = Callable[..., ca.Function]


def _default_simulator(loop: Any, *, dt: float, n_steps: int) -> ca.Function:
    from workbench.sim.integrators import rk4_simulator

    return rk4_simulator(loop, dt=dt, n_steps=n_steps)


@dataclass(frozen=True, eq=False)
class Response:
    """One simulated response: output times ``t``, output ``y``, final state ``x_final``."""

    t: np.ndarray
    y: np.ndarray
    x_final: np.ndarray


@dataclass(frozen=True, eq=False)
class WorstCaseProblem:
    """Everything a search needs; build it with :func:`build_problem`.

    Attributes
    ----------
    loop : ClosedLoop
        The closed loop searched (``rhs``, ``x0``, ``state_labels``, ``setup``).
    simulator : casadi.Function
        ``(x0, d, r, on) -> (x, y, u, tip)`` over ``n_steps`` steps of ``dt``.
    theta_star : numpy.ndarray or None
        Reference of the ``drift`` objective (adaptive loops only): the design plant's matching
        parameters, or ``theta(0)`` when ``drift_from == "theta0"``.
    """

    controller: str
    objective: str
    plant_name: str
    dbar: float
    horizon: float
    grid: float
    dt: float
    window_start: float
    rate_bound: float | None
    energy_bound: float | None
    loop: Any
    simulator: ca.Function
    theta_index: tuple[int, ...] = ()
    theta_star: np.ndarray | None = None
    natural_frequencies_hz: tuple[float, ...] = ()
    drift_from: str = "theta_star"
    grid_method: str = "user"
    fast_factory: Callable[[], ca.Function] | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    plain_factory: Callable[[], ca.Function] | None = None

    @cached_property
    def fast_simulator(self) -> ca.Function:
        """The compiled (JIT, first derivatives) simulator if available, else ``simulator``:
        what the gradient method differentiates."""
        return self.fast_factory() if self.fast_factory is not None else self.simulator

    @cached_property
    def plain_simulator(self) -> ca.Function:
        """What :meth:`simulate` runs: :attr:`fast_simulator` once it is built (a gradient
        search builds it first), else the compiled simulator without derivatives, a fifth of
        its compile time (the searches that only simulate, and the exact optimum of a linear
        loop, never differentiate), else ``simulator``. The forward code is the same."""
        if "fast_simulator" in self.__dict__ or self.plain_factory is None:
            return self.fast_simulator
        return self.plain_factory()

    @property
    def n_cells(self) -> int:
        """Number of piecewise-constant disturbance values."""
        return int(round(self.horizon / self.grid))

    @property
    def steps_per_cell(self) -> int:
        return int(round(self.grid / self.dt))

    @property
    def n_steps(self) -> int:
        return self.n_cells * self.steps_per_cell

    @property
    def times(self) -> np.ndarray:
        """Output times: the state after each integration step, ``t_k = (k + 1) dt``."""
        return (np.arange(self.n_steps) + 1) * self.dt

    @property
    def window(self) -> np.ndarray:
        """Boolean mask of the output times inside ``[window_start, T]``."""
        return self.times >= self.window_start - 1e-12

    @property
    def cell_times(self) -> np.ndarray:
        """Start time of each disturbance cell."""
        return np.arange(self.n_cells) * self.grid

    @property
    def linear(self) -> bool:
        return self.controller in LINEAR_CONTROLLERS

    @property
    def constrained(self) -> bool:
        """True when a rate or energy bound restricts the disturbance beyond ``|d| <= dbar``."""
        return self.rate_bound is not None or self.energy_bound is not None

    # ------------------------------------------------------------ signals

    def expand(self, d: np.ndarray | ca.MX) -> Any:
        """Cell values (length ``n_cells``) -> one value per integration step (row vector)."""
        if isinstance(d, ca.MX):
            return ca.kron(ca.reshape(d, 1, self.n_cells), ca.DM.ones(1, self.steps_per_cell))
        return np.repeat(np.asarray(d, float).ravel(), self.steps_per_cell)[None, :]

    def project(self, d: np.ndarray) -> np.ndarray:
        """A feasible signal near *d*: clipped to ``dbar``, rate-limited, energy-scaled."""
        out = np.clip(np.asarray(d, float).ravel(), -self.dbar, self.dbar)
        if self.rate_bound is not None:
            step = self.rate_bound * self.grid
            for j in range(1, out.size):
                out[j] = out[j - 1] + np.clip(out[j] - out[j - 1], -step, step)
        if self.energy_bound is not None:
            energy = self.grid * float(out @ out)
            if energy > self.energy_bound:
                out *= math.sqrt(self.energy_bound / energy)
        return out

    def feasible(self, d: np.ndarray, *, tol: float = 1e-9) -> bool:
        """Whether *d* satisfies every bound (to *tol*, relative)."""
        d = np.asarray(d, float).ravel()
        ok = bool(np.all(np.abs(d) <= self.dbar * (1 + tol)))
        if self.rate_bound is not None:
            ok &= bool(np.all(np.abs(np.diff(d)) <= self.rate_bound * self.grid * (1 + tol) + tol))
        if self.energy_bound is not None:
            ok &= self.grid * float(d @ d) <= self.energy_bound * (1 + tol)
        return ok

    # ------------------------------------------------------------ simulation and objectives

    def simulate(self, d: np.ndarray) -> Response:
        """Simulate the loop under cell values *d* with the fixed-step integrator."""
        out = self.plain_simulator(
            x0=self.loop.x0,
            d=self.expand(d),
            r=np.zeros((1, self.n_steps)),
            on=np.ones((1, self.n_steps)),
        )
        x = np.array(out["x"])
        return Response(self.times, np.array(out["y"]).ravel(), x[:, -1].copy())

    def states(self, d: np.ndarray) -> np.ndarray:
        """The loop's states after every step under *d* (``nx x n_steps``)."""
        out = self.plain_simulator(
            x0=self.loop.x0,
            d=self.expand(d),
            r=np.zeros((1, self.n_steps)),
            on=np.ones((1, self.n_steps)),
        )
        return np.array(out["x"])

    def with_dbar(self, dbar: float) -> WorstCaseProblem:
        """The same problem (same compiled simulators) with another disturbance bound."""
        from dataclasses import replace

        def fast() -> ca.Function:
            return self.fast_simulator

        def plain() -> ca.Function:
            return self.plain_simulator

        return replace(self, dbar=float(dbar), fast_factory=fast, plain_factory=plain)

    def value(self, traj: Response) -> float:
        """The objective (to maximise) of a simulated trajectory."""
        y = np.asarray(traj.y).ravel()
        if not np.all(np.isfinite(y)) or not np.all(np.isfinite(traj.x_final)):
            return float("inf")
        mask = traj.t >= self.window_start - 1e-12
        if self.objective == "peak":
            return float(np.max(np.abs(y[mask])))
        if self.objective == "final":
            return float(abs(y[-1]))
        if self.objective == "energy":
            return float(np.sum(y[mask] ** 2) * self.dt)
        theta = traj.x_final[list(self.theta_index)]
        assert self.theta_star is not None
        return float(np.linalg.norm(theta - self.theta_star))

    def peak_index(self, traj: Response) -> int:
        """Index of the largest ``|y|`` inside the window."""
        y = np.abs(np.asarray(traj.y).ravel())
        y[~(traj.t >= self.window_start - 1e-12)] = -1.0
        return int(np.argmax(y))

    def symbolic_target(
        self, d: ca.MX, pick: ca.MX, *, fast: bool = True
    ) -> tuple[ca.MX, ca.MX, ca.MX]:
        r"""Smooth CasADi objective of the gradient method (to maximise) and the response.

        ``peak`` and ``final`` become :math:`\sum_k p_k y(t_k)`, with *pick* a one-hot row over
        the output times choosing a candidate time (the sign does not matter for these loops,
        which are odd in ``d``: ``-d`` gives ``-y`` and the same ``theta``). ``energy`` is used as
        it is, ``drift`` squared; *pick* is then ignored. ``fast=False`` uses the uncompiled
        simulator, which has derivatives of every order (for exact Hessians).

        Returns
        -------
        J, y, x_final : casadi.MX
        """
        sim = self.fast_simulator if fast else self.simulator
        out = sim(
            x0=self.loop.x0,
            d=self.expand(d),
            r=ca.DM.zeros(1, self.n_steps),
            on=ca.DM.ones(1, self.n_steps),
        )
        y, x_final = out["y"], out["x"][:, -1]
        if self.objective in ("peak", "final"):
            J = ca.dot(ca.vec(y), ca.vec(pick))
        elif self.objective == "energy":
            first = int(np.argmax(self.window))
            J = ca.sumsqr(y[0, first:]) * self.dt
        else:
            assert self.theta_star is not None
            J = ca.sumsqr(x_final[list(self.theta_index)] - ca.DM(self.theta_star))
        return J, y, x_final


def validate(
    *,
    controller: str,
    objective: str,
    dbar: float,
    horizon: float,
    grid: float | str,
    dt: float,
    method: str | None = None,
    budget: int | None = None,
) -> None:
    """Raise a one-line :class:`ParameterError` for any broken input of a worst-case search."""
    if controller not in CONTROLLERS:
        raise ParameterError(
            f"controller must be one of {', '.join(CONTROLLERS)}, got {describe(controller)}"
        )
    if objective not in OBJECTIVES:
        raise ParameterError(
            f"objective must be one of {', '.join(OBJECTIVES)}, got {describe(objective)}"
        )
    if method is not None and method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {describe(method)}")
    if objective == "drift" and controller not in ADAPTIVE_CONTROLLERS:
        raise ParameterError(
            "objective 'drift' needs an adaptive controller (mrac or mrac_smc), "
            f"got {describe(controller)}"
        )
    if not (isinstance(dbar, int | float) and math.isfinite(dbar) and dbar > 0):
        raise ParameterError(f"dbar must be a finite number > 0, got {describe(dbar)}")
    if budget is not None and (not isinstance(budget, int) or budget < 1):
        raise ParameterError(f"budget must be an integer >= 1, got {describe(budget)}")
    if grid == AUTO:  # resolved from the loop by build_problem
        if not (math.isfinite(horizon) and horizon > 0):
            raise ParameterError(f"horizon must be a finite number > 0, got {describe(horizon)}")
        return
    if isinstance(grid, str):
        raise ParameterError(f"worstcase.grid must be 'auto' or a number > 0, got {grid!r}")
    if not (math.isfinite(horizon) and horizon >= grid > 0):
        raise ParameterError(
            f"horizon must be >= one grid step ({grid} s), got {describe(horizon)}"
        )
    ratio = grid / dt
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ParameterError(
            f"worstcase.grid must be a multiple of simulation.dt = {dt}, got {describe(grid)}"
        )
    cells = horizon / grid  # else the search would score [0, round(T / grid) grid], not [0, T]
    if abs(cells - round(cells)) > 1e-9 * max(1.0, cells):
        raise ParameterError(
            f"worstcase.grid must divide the horizon {horizon} s, got {describe(grid)}"
        )


def build_problem(
    study: Study,
    *,
    controller: str,
    objective: str = "peak",
    plant: str | None = None,
    dbar: float | None = None,
    horizon: float | None = None,
    loop: Any | None = None,
    simulator: Simulator | None = None,
    jit: bool | None = None,
    drift_from: str = "theta_star",
) -> WorstCaseProblem:
    """Assemble the problem from ``study.worstcase`` (arguments override the study's values).

    Parameters
    ----------
    study : Study
        Supplies ``worstcase`` (bounds, grid, window), ``simulation.dt`` and the controller.
    controller, objective : str
        See :data:`CONTROLLERS`, :data:`OBJECTIVES`.
    plant : {"design", "truth"}, optional
        Plant the loop is closed around (default ``worstcase.plant``).
    dbar, horizon : float, optional
        Override ``worstcase.dbar`` / ``worstcase.horizon``.
    loop : ClosedLoop, optional
        A ready loop (default: :func:`workbench.control.loop.build_closed_loop`).
    simulator : callable, optional
        ``(loop, *, dt, n_steps) -> casadi.Function``; default
        :func:`workbench.sim.integrators.rk4_simulator`.
    """
    w = study.worstcase
    which = plant or w.plant
    if which not in ("design", "truth"):
        raise ParameterError(f"plant must be one of design, truth, got {describe(which)}")
    T = float(w.horizon if horizon is None else horizon)
    d_max = float(w.dbar if dbar is None else dbar)
    dt = float(study.simulation.dt)
    validate(controller=controller, objective=objective, dbar=d_max, horizon=T, grid=w.grid, dt=dt)
    if w.window_start >= T:
        raise ParameterError(
            f"worstcase.window_start must be < the horizon {T} s, got {w.window_start}"
        )
    if loop is None:
        from workbench.control.loop import build_closed_loop
        from workbench.plant.from_study import plant_for

        loop = build_closed_loop(study, controller=controller, plant=plant_for(study, which))
    cells = resolve_grid(w.grid, loop, dt=dt, horizon=T)
    grid, dt = cells.grid, cells.dt
    validate(controller=controller, objective=objective, dbar=d_max, horizon=T, grid=grid, dt=dt)
    theta_index: tuple[int, ...] = ()
    theta_star = None
    if drift_from not in ("theta_star", "theta0"):
        raise ParameterError(f"drift_from must be one of theta_star, theta0, got {drift_from!r}")
    if objective == "drift":
        theta_index = tuple(i for i, s in enumerate(loop.state_labels) if s.startswith("theta_"))
        if drift_from == "theta0":
            theta_star = np.asarray(loop.x0, float)[list(theta_index)]
        else:
            theta_star = _theta_star_design(study, loop)
    n_steps = int(round(T / grid)) * int(round(grid / dt))
    t0 = time.perf_counter()
    sim = (simulator or _default_simulator)(loop, dt=dt, n_steps=n_steps)
    use_jit = study.simulation.jit if jit is None else jit
    fast: Callable[[], ca.Function] | None = None
    plain: Callable[[], ca.Function] | None = None
    if simulator is None and use_jit:
        from workbench.sim.integrators import rk4_simulator

        fast = partial(rk4_simulator, loop, dt=dt, n_steps=n_steps, jit=True)
        plain = partial(fast, jit_derivatives=False)

    omegas = tuple(getattr(loop.plant, "natural_frequencies_rad_s", ()) or ())
    return WorstCaseProblem(
        controller=controller,
        objective=objective,
        plant_name=which,
        dbar=d_max,
        horizon=T,
        grid=float(grid),
        dt=dt,
        window_start=float(w.window_start),
        rate_bound=w.rate_bound,
        energy_bound=w.energy_bound,
        loop=loop,
        simulator=sim,
        theta_index=theta_index,
        theta_star=theta_star,
        natural_frequencies_hz=tuple(o / (2 * math.pi) for o in omegas),
        drift_from=drift_from,
        grid_method=cells.method,
        fast_factory=fast,
        extra={"build_s": time.perf_counter() - t0, "grid": cells.to_dict()},
        plain_factory=plain,
    )


def _theta_star_design(study: Study, loop: Any) -> np.ndarray:
    given = loop.setup.get("theta_star") if isinstance(loop.setup, dict) else None
    if given is not None:
        return np.asarray(given, float).ravel()
    from workbench.control.matching import theta_star
    from workbench.plant.from_study import plant_for

    return np.asarray(theta_star(plant_for(study, "design"), study.mrac), float).ravel()
