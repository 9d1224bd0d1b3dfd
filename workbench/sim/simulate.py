"""Simulate closed loops: single scenario runs and batches of runs.

Public interface
----------------
``rk4_simulator(loop, *, dt, n_steps, jit=False, jit_derivatives=True) -> casadi.Function`` and
``cvodes_simulator(loop, *, dt, n_steps, rtol=1e-12, atol=1e-14) -> casadi.Function``
(from :mod:`workbench.sim.integrators`): ``sim(x0, d, r, on) -> (x, y, u, tip)``, ``d, r, on`` of
shape ``1 x n_steps`` held over each step, ``x`` the ``nx x n_steps`` states after each step.

``simulate_scenario(study, scenario_name, controller, *, plant=None, method=None, jit=None,
seed=None) -> Trajectory``: one scenario (signals from :mod:`workbench.sim.signals`), ``plant``
defaulting to ``workbench.plant.from_study.plant_for(study, scenario.plant)``, ``method`` to
``study.simulation.method`` (``"rk4"`` or ``"cvodes"``), ``jit`` to ``study.simulation.jit``.
A step that makes RK4 unstable on the loop (``check_rk4_step(loop, dt)``:
:math:`h \\max|\\lambda| \\ge 2.5` at ``x0``) is a :class:`~workbench.errors.ParameterError`.

``simulate_batch(loop, *, dt, d, r, on, x0=None, jit=False) -> BatchRuns``: ``N`` runs at
once (``d``, ``r``, ``on``: ``N x n_steps``; ``x0``: ``N x nx`` for parameter sets in the initial
state such as theta(0)), through ``Function.map``.

``monte_carlo(...)`` lives in :mod:`workbench.sim.monte_carlo` (per-seed metrics over forked
processes, several seeds in lockstep through one compiled loop).

The ``workbench simulate`` command (every controller on a scenario) is in
:mod:`workbench.sim.scenario`.

Divergence
----------
A blow-up is an outcome of the closed loop, not an error of the input, so it is *flagged*:
:attr:`Trajectory.divergence` is ``None`` or ``{"time_s", "state", "value"}`` for the first
state that became NaN/inf or exceeded ``study.simulation.divergence_threshold`` in magnitude, and
the metrics of a diverged run are ``inf`` with ``diverged: true``. Callers that want an exception
call :meth:`Trajectory.raise_if_diverged` (:class:`~workbench.errors.DivergenceError`).

A loop that stays bounded but becomes stiffer than ``simulation.dt`` resolves is not an
outcome but a mismatch of the study's gains and step: with ``method = "cvodes"`` a step that
needs more than :func:`~workbench.sim.integrators.cvodes_step_limit` internal steps ends the
run at once with a :class:`~workbench.errors.ParameterError` naming ``simulation.method`` (and
``mrac.gamma`` for the adaptive loops).
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.control.loop import CONTROLLERS, ClosedLoop, build_closed_loop
from workbench.errors import DivergenceError, ParameterError
from workbench.plant.from_study import plant_for
from workbench.plant.model import Plant
from workbench.runtime.limits import require_memory, simulation_bytes
from workbench.sim.integrators import (
    RK4_LIMIT,
    cvodes_simulator,
    cvodes_step_limit,
    evaluate,
    rk4_simulator,
)
from workbench.sim.signals import scenario_signals
from workbench.study.model import Study

__all__ = [
    "BatchRuns",
    "Trajectory",
    "cvodes_simulator",
    "find_divergence",
    "rk4_simulator",
    "simulate_batch",
    "simulate_scenario",
]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One simulated run. Arrays have one row per output time ``t`` (``t[0] = 0``).

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.with_overrides(
    ...     wb.load_study(), {"scenarios.fig2.duration": 1.0, "scenarios.fig2.control_on": 0.5}
    ... )
    >>> tr = wb.simulate_scenario(study, "fig2", "mrac", jit=False)
    >>> tr.controller, tr.plant, tr.state_labels[-2:], float(tr.state("theta_1")[0])
    ('mrac', 'design', ('ym', 'ym_dot'), -4.0)
    """

    controller: str
    plant: str
    t: np.ndarray
    x: np.ndarray  # (len(t), nx)
    y: np.ndarray
    u: np.ndarray
    tip: np.ndarray
    d: np.ndarray  # held disturbance, sampled at t (value of the step starting there)
    r: np.ndarray
    state_labels: tuple[str, ...]
    setup: dict[str, Any]
    control_on: float
    divergence: dict[str, Any] | None

    @property
    def theta(self) -> np.ndarray:
        """``(len(t), 2n)`` adaptive estimates over time."""
        cols = [i for i, s in enumerate(self.state_labels) if s.startswith("theta_")]
        return self.x[:, cols]

    def state(self, label: str) -> np.ndarray:
        """The trajectory of the state called *label*."""
        if label not in self.state_labels:
            raise ParameterError(f"state must be one of {list(self.state_labels)}, got {label!r}")
        return self.x[:, self.state_labels.index(label)]

    def _repr_html_(self) -> str:
        from workbench.notebook import html_table

        after = self.t >= self.control_on
        rows: list[tuple[str, Any]] = [
            ("controller", self.controller),
            ("plant", self.plant),
            ("duration (s)", float(self.t[-1])),
            ("samples", int(self.t.size)),
            ("control on (s)", self.control_on),
            ("y rms", float(np.sqrt(np.mean(self.y**2)))),
            ("y peak", float(np.max(np.abs(self.y)))),
            (
                "y rms after control on",
                float(np.sqrt(np.mean(self.y[after] ** 2))) if after.any() else None,
            ),
            ("tip peak (m)", float(np.max(np.abs(self.tip)))),
            ("u peak (V)", float(np.max(np.abs(self.u)))),
            ("states", ", ".join(self.state_labels)),
            (
                "diverged",
                "no" if self.divergence is None else f"at t = {self.divergence['time_s']:.6g} s",
            ),
        ]
        return html_table(rows)

    def raise_if_diverged(self) -> None:
        if self.divergence is not None:
            dv = self.divergence
            raise DivergenceError(
                f"{self.controller} on the {self.plant} plant diverged at t = {dv['time_s']:.6g} s "
                f"(state {dv['state']} = {dv['value']:.3g})"
            )


def find_divergence(
    x: np.ndarray, t: np.ndarray, labels: tuple[str, ...], threshold: float
) -> dict[str, Any] | None:
    """First (time, state) where ``x`` (rows = times) is non-finite or beyond *threshold*."""
    if threshold < np.inf and bool(np.all(np.abs(x) <= threshold)):  # NaN compares False
        return None  # the common case in one pass: everything finite and within the threshold
    bad = ~np.isfinite(x) | (np.abs(np.nan_to_num(x, nan=np.inf)) > threshold)
    rows = np.flatnonzero(bad.any(axis=1))
    if rows.size == 0:
        return None
    k = int(rows[0])
    i = int(np.flatnonzero(bad[k])[0])
    return {"time_s": float(t[k]), "state": labels[i], "value": float(x[k, i])}


def _plant(study: Study, which: str, plant: Plant | None) -> Plant:
    """*plant*, or the study's ``which`` ("design" | "truth") plant from the FEM."""
    return plant if plant is not None else plant_for(study, which)


def check_rk4_step(loop: ClosedLoop, dt: float) -> None:
    """ParameterError unless ``dt`` keeps RK4 stable on the loop linearized at ``x0``.

    .. math:: h \\max_i |\\lambda_i(\\partial f/\\partial x)| < 2.5
    """
    x = ca.SX.sym("x", loop.n_states)
    jac = ca.Function("loop_jacobian", [x], [ca.jacobian(loop.rhs(x, 0.0, 0.0, 1.0)[0], x)])
    fastest = float(np.max(np.abs(np.linalg.eigvals(np.array(jac(loop.x0))))))
    if dt * fastest >= RK4_LIMIT:
        raise ParameterError(
            f"simulation.dt must be < {RK4_LIMIT / fastest:.3g} s for RK4 to be stable on the "
            f"{loop.plant.name} loop (fastest pole {fastest:.4g} rad/s), got {dt}"
        )


def _simulator(
    loop: ClosedLoop, dt: float, n: int, method: str, jit: bool, threshold: float = 1e8
) -> ca.Function:
    if method == "rk4":
        check_rk4_step(loop, dt)
        return rk4_simulator(loop, dt=dt, n_steps=n, jit=jit, jit_derivatives=False)
    if method == "cvodes":
        return cvodes_simulator(loop, dt=dt, n_steps=n, divergence_threshold=threshold)
    raise ParameterError(f"method must be one of rk4, cvodes, got {method!r}")


def _cvodes_failure(
    exc: RuntimeError, study: Study, scenario_name: str, loop: ClosedLoop
) -> Exception:
    """The ParameterError for a CVODES run that gave up (*exc* itself for any other error).

    CVODES fails a step with ``CV_TOO_MUCH_WORK`` past :func:`cvodes_step_limit` internal
    steps: the loop has become stiffer than ``simulation.dt`` resolves, which is a property of
    the study's gains and step, not an outcome to flag like a divergence.
    """
    text = str(exc)
    flag = next((w for w in text.replace('"', " ").split() if w.startswith("CV_")), None)
    if flag is None:
        return exc
    dt = study.simulation.dt
    cause = ""
    if loop.controller in ("mrac", "mrac_smc"):
        gains = ", ".join(f"{g:g}" for g in study.mrac.gamma)
        cause = f" (a large adaptation gain can cause this: mrac.gamma = [{gains}])"
    work = (
        f"needs more than {cvodes_step_limit(dt)} internal steps"
        if flag == "CV_TOO_MUCH_WORK"
        else f"fails ({flag})"
    )
    return ParameterError(
        f"simulation.method = 'cvodes' {work} in one simulation.dt = {dt:g} s step of the "
        f"{loop.controller} loop of scenarios.{scenario_name} ({loop.plant.name} plant): the "
        f"loop became stiffer than that step resolves, so rk4 at this step is likely unstable too"
        f"{cause}; use a smaller simulation.dt or smaller gains"
    )


def simulate_scenario(
    study: Study,
    scenario_name: str,
    controller: str,
    *,
    plant: Plant | None = None,
    method: str | None = None,
    jit: bool | None = None,
    seed: int | None = None,
) -> Trajectory:
    """Simulate scenario *scenario_name* with *controller*; see the module docstring.

    Parameters
    ----------
    study : Study
        Supplies the scenario, the controller settings and ``simulation`` (step, method, JIT).
    scenario_name : str
        A key of ``study.scenarios`` (``"fig2"`` ... ``"fig6"`` in the paper's study).
    controller : str
        One of :data:`workbench.control.loop.CONTROLLERS`.
    plant : Plant, optional
        The plant to control; default the scenario's own (``scenarios.<name>.plant``).
    method : {"rk4", "cvodes"}, optional
        Integrator; default ``study.simulation.method``.
    jit : bool, optional
        Compile the RK4 loop to C; default ``study.simulation.jit``.
    seed : int, optional
        Seed of the scenario's noise, replacing the study's.

    Returns
    -------
    Trajectory

    Raises
    ------
    ParameterError
        Unknown scenario, controller or method; a step RK4 cannot take stably; a CVODES step
        past its work limit (a loop stiffer than ``simulation.dt`` resolves).

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.with_overrides(
    ...     wb.load_study(), {"scenarios.fig2.duration": 2.0, "scenarios.fig2.control_on": 0.5}
    ... )
    >>> tr = wb.simulate_scenario(study, "fig2", "mrac_smc", jit=False)
    >>> float(tr.t[-1]), tr.t.shape, tr.theta.shape, tr.divergence
    (2.0, (2001,), (2001, 4), None)
    """
    sc = study.scenario(scenario_name)
    if controller not in CONTROLLERS:
        raise ParameterError(
            f"controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}"
        )
    p = _plant(study, sc.plant, plant)
    sim_opts = study.simulation
    loop = build_closed_loop(
        study, controller=controller, plant=p, eta=study.eta_for(scenario_name)
    )
    steps = int(round(sc.duration / sim_opts.dt))
    require_memory(
        simulation_bytes(steps, loop.n_states),
        f"scenarios.{scenario_name}.duration / simulation.dt = {steps} steps of "
        f"{loop.n_states} states",
    )
    d, r, on = scenario_signals(study, scenario_name, p, seed=seed)
    n, dt = d.size, sim_opts.dt
    sim = _simulator(
        loop,
        dt,
        n,
        method or sim_opts.method,
        sim_opts.jit if jit is None else jit,
        sim_opts.divergence_threshold,
    )
    try:
        # a failing CVODES step makes CasADi print the inputs of every enclosing Function
        with contextlib.redirect_stderr(io.StringIO()):
            xs, ys, us, tips = evaluate(sim, loop.x0, d[None, :], r[None, :], on[None, :])
    except RuntimeError as exc:
        raise _cvodes_failure(exc, study, scenario_name, loop) from None
    y0, u0, tip0 = (float(v) for v in loop.rhs(loop.x0, d[0], r[0], on[0])[1:])
    every = int(round(sim_opts.output_dt / dt))
    keep = slice(every - 1, None, every)
    t = np.concatenate([[0.0], (np.arange(n)[keep] + 1) * dt])
    x = np.vstack([loop.x0[None, :], xs.T[keep]])
    hold = np.concatenate([[0], np.arange(n)[keep] + 1])
    hold = np.minimum(hold, n - 1)
    setup = {
        **loop.setup,
        "controller": {
            **loop.setup["controller"],
            "control_on_s": sc.control_on,
            "reference_input": sc.reference.model_dump(mode="json"),
        },
    }
    return Trajectory(
        controller=controller,
        plant=p.name,
        t=t,
        x=x,
        y=np.concatenate([[y0], ys.ravel()[keep]]),
        u=np.concatenate([[u0], us.ravel()[keep]]),
        tip=np.concatenate([[tip0], tips.ravel()[keep]]),
        d=d[hold],
        r=r[hold],
        state_labels=loop.state_labels,
        setup=setup,
        control_on=sc.control_on,
        divergence=find_divergence(x, t, loop.state_labels, sim_opts.divergence_threshold),
    )


@dataclass(frozen=True, eq=False)
class BatchRuns:
    """``N`` runs of one loop: outputs ``(N, n_steps)``, final states ``(N, nx)``."""

    y: np.ndarray
    u: np.ndarray
    tip: np.ndarray
    x_final: np.ndarray
    finite: np.ndarray  # (N,) bool: no NaN/inf anywhere in the run's outputs


def _as_rows(name: str, value: np.ndarray | float, n_runs: int, n_steps: int) -> np.ndarray:
    a = np.asarray(value, float)
    if a.ndim == 0:
        return np.full((n_runs, n_steps), float(a))
    a = np.atleast_2d(a)
    if a.shape == (1, n_steps):
        return np.repeat(a, n_runs, axis=0)
    if a.shape != (n_runs, n_steps):
        raise ParameterError(f"{name} must have shape ({n_runs}, {n_steps}), got {a.shape}")
    return a


def simulate_batch(
    loop: ClosedLoop,
    *,
    dt: float,
    d: np.ndarray,
    r: np.ndarray | float = 0.0,
    on: np.ndarray | float = 1.0,
    x0: np.ndarray | None = None,
    jit: bool = False,
    chunk: int = 64,
    simulator: ca.Function | None = None,
) -> BatchRuns:
    """RK4 runs of *loop* for every row of *d* (and *r*, *on*, *x0*), ``chunk`` at a time.

    *simulator* (a prebuilt :func:`rk4_simulator` of the same loop, ``dt`` and length) saves
    rebuilding it when called repeatedly.
    """
    d = np.atleast_2d(np.asarray(d, float))
    n_runs, n_steps = d.shape
    r_rows = _as_rows("r", r, n_runs, n_steps)
    on_rows = _as_rows("on", on, n_runs, n_steps)
    x0s = np.tile(loop.x0, (n_runs, 1)) if x0 is None else np.atleast_2d(np.asarray(x0, float))
    if x0s.shape != (n_runs, loop.n_states):
        raise ParameterError(f"x0 must have shape ({n_runs}, {loop.n_states}), got {x0s.shape}")
    if not isinstance(chunk, int) or chunk < 1:
        raise ParameterError(f"chunk must be an integer >= 1, got {chunk!r}")
    sim = simulator or rk4_simulator(loop, dt=dt, n_steps=n_steps, jit=jit, jit_derivatives=False)
    outs: dict[str, list[np.ndarray]] = {"y": [], "u": [], "tip": [], "x": []}
    maps: dict[int, ca.Function] = {}
    for lo in range(0, n_runs, chunk):
        hi = min(lo + chunk, n_runs)
        m = hi - lo
        if m not in maps:
            maps[m] = sim.map(m)
        xs, ys, us, tips = evaluate(
            maps[m], x0s[lo:hi].T, _flat(d[lo:hi]), _flat(r_rows[lo:hi]), _flat(on_rows[lo:hi])
        )
        outs["x"].append(xs.reshape(loop.n_states, m, n_steps)[:, :, -1].T)
        for key, val in (("y", ys), ("u", us), ("tip", tips)):
            outs[key].append(val.reshape(m, n_steps))
    y, u, tip = (np.vstack(outs[k]) for k in ("y", "u", "tip"))
    x_final = np.vstack(outs["x"])
    finite = np.isfinite(y).all(axis=1) & np.isfinite(x_final).all(axis=1)
    return BatchRuns(y=y, u=u, tip=tip, x_final=x_final, finite=finite)


def _flat(rows: np.ndarray) -> np.ndarray:
    """Rows ``(m, n)`` -> ``1 x (m n)`` as ``Function.map`` expects (run after run)."""
    return rows.reshape(1, -1)
