r"""Gradient-based direct optimal control of the worst disturbance (method ``ocp``).

Single shooting on the compiled fixed-step integrator: the decision variables are the
piecewise-constant disturbance values :math:`d_j`, the response is the integrator's output and
every derivative is CasADi's algorithmic differentiation of that same integrator (exact, no finite
differences).

Smooth objective. The peak :math:`\max_k |y(t_k)|` is not differentiable; it is replaced by
:math:`y(t_{k^*})` at one candidate time :math:`k^*` per start (the end of the window first, then
the times where the best response so far peaks), so each start solves a smooth problem, and the
true peak of every iterate is recorded. The loops are odd in ``d`` (``-d`` gives ``-y``), so the
sign of the target does not matter.

Solvers (``solver="auto"`` picks):

* peak or final value of a loop that :func:`~workbench.worstcase.linear.bounds.linearise` verifies
  to be linear, with no rate or energy bound: :math:`y(t_k)` is linear in :math:`d` and the
  feasible set a box, so the optimum is the vertex :math:`\bar d\,\mathrm{sign}(g)` of the
  coefficients :math:`g_j` of the cells, at the end of the horizon (from rest, a later
  :math:`t_k` sums the same coefficients over more cells). The coefficients are the loop's
  impulse response integrated exactly over each cell
  (:func:`~workbench.worstcase.linear.bounds.l1_grid`, matrix exponentials, no gradient and so
  no compiled derivatives), and the signal is simulated once (``exact_linear``). The
  sign-of-gradient ascent below (``solver="sign"``) reaches the same vertex in one step and
  confirms it with a second gradient (two adjoint sweeps through the compiled derivatives);
* peak or final value of another linear loop (``open_loop``, ``fixed``, ``ideal``), and any problem
  with rate or energy bounds: IPOPT with the exact Hessian (for a linear loop's ``y(t_k)`` it is
  zero and IPOPT converges in about ten iterations) or otherwise L-BFGS (``limited-memory``), the
  objective scaled to O(1) by the gradient's l1 norm at the start so that L-BFGS does not crawl.
  When :func:`~workbench.worstcase.linear.bounds.linearise` verifies that the loop is linear, the
  single-shooting objective is written in its exact affine form
  :math:`y_k(d) = y_k(d_0) + \nabla y_k(d_0)^T (d - d_0)`, the gradient from one adjoint sweep of
  the (compiled) integrator, so that IPOPT need not differentiate the integrator twice;
* everything else (adaptive loops, the convex energy of a linear loop) without extra bounds:
  sign-of-gradient ascent, the bang-bang update
  :math:`d \leftarrow \bar d\,\mathrm{sign}(\nabla_d J)` from one adjoint sweep, with a
  backtracking convex combination when a full switch does not improve :math:`J` (exact Hessians
  over a thousand values are impractical for the adaptive loop).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import casadi as ca
import numpy as np

from workbench.runtime.interrupts import deferred_interrupt
from workbench.runtime.lru import kept
from workbench.sim import reuse
from workbench.sim.integrators import evaluate
from workbench.worstcase.linear.bounds import LinearLoop, l1_grid, linearise
from workbench.worstcase.problem import (
    BudgetExhausted,
    Response,
    SearchOutcome,
    Tracker,
    WorstCaseProblem,
)

SOLVERS = ("auto", "ipopt", "sign")


def _pick(problem: WorstCaseProblem, index: int) -> np.ndarray:
    row = np.zeros(problem.n_steps)
    row[index] = 1.0
    return row


def _starts(problem: WorstCaseProblem, count: int, seed: int) -> list[np.ndarray]:
    """Initial signals: rest (or a resonant sine for energy/drift), then seeded random ones."""
    rng = np.random.default_rng(seed)
    t = problem.cell_times + 0.5 * problem.grid
    freq = problem.natural_frequencies_hz[0] if problem.natural_frequencies_hz else 1.0
    first = (
        np.zeros(problem.n_cells)
        if problem.objective in ("peak", "final")
        else problem.dbar * np.sin(2 * math.pi * freq * t)
    )
    out = [problem.project(first)]
    for _ in range(count - 1):
        out.append(problem.project(problem.dbar * rng.uniform(-1, 1, problem.n_cells)))
    return out


class _Functions:
    """The compiled objective, its gradient and the response, shared by every start (and, by
    :func:`_functions`, by every search of the same target in a process)."""

    def __init__(self, problem: WorstCaseProblem, *, fast: bool) -> None:
        d = ca.MX.sym("d", problem.n_cells)
        pick = ca.MX.sym("pick", problem.n_steps)
        J, y, x_final = problem.symbolic_target(d, pick, fast=fast)
        self.d, self.pick, self.J = d, pick, J
        self.fg = ca.Function("wc_fg", [d, pick], [J, ca.gradient(J, d), y, x_final])
        #: the simulator the target calls, held so that its id in :func:`_functions`'s key
        #: cannot be taken by another object while the entry lives
        self.simulator = problem.fast_simulator if fast else problem.simulator

    def evaluate(
        self, problem: WorstCaseProblem, tracker: Tracker, d: np.ndarray, pick: np.ndarray
    ) -> tuple[float, np.ndarray]:
        """Smooth objective and gradient at *d*; records the true objective of the response."""
        if tracker.simulations >= tracker.budget:
            raise BudgetExhausted
        tracker.simulations += 1
        tracker.gradients += 1
        if tracker.progress is not None:
            tracker.progress.count = tracker.simulations
        # straight into numpy (CasADi's DM conversion of a 20 000-sample response is slower)
        with deferred_interrupt():  # a Ctrl-C inside CasADi would wreck the call
            J, g, y, xf = evaluate(self.fg, d, pick)
        traj = Response(problem.times, y.ravel(), xf.ravel())
        tracker.offer(d, problem.value(traj))
        self.last = traj  # the response of the last evaluation (of whichever search)
        return float(J.item()), np.asarray(g).ravel()


#: The searches' targets built in this process (:func:`_functions`), at most FUNCTIONS_KEPT.
_BUILT: OrderedDict[tuple[Any, ...], _Functions] = OrderedDict()
FUNCTIONS_KEPT = 16


def _functions(problem: WorstCaseProblem, *, fast: bool) -> _Functions:
    """:class:`_Functions` of *problem*, built once per process for every search of the same
    target: the same simulator (by identity: :meth:`WorstCaseProblem.with_dbar` keeps it), the
    same initial state, cells, objective and its data. ``dbar`` is not part of it (it bounds
    the signals, not the target), so the searches of one loop at several ``dbar`` (a region's
    found peaks, a drift bisection) share one target instead of each building the graph and its
    gradient again (about 0.06 s each, measured on the paper study's loops). Outside
    :func:`workbench.sim.reuse.uncached` only."""
    if not reuse.enabled():
        return _Functions(problem, fast=fast)
    sim = problem.fast_simulator if fast else problem.simulator
    star = None if problem.theta_star is None else np.asarray(problem.theta_star, float)
    key = (
        id(sim),
        fast,
        problem.objective,
        problem.n_cells,
        problem.steps_per_cell,
        problem.dt,
        int(np.argmax(problem.window)) if problem.objective == "energy" else None,
        np.asarray(problem.loop.x0, float).tobytes(),
        tuple(problem.theta_index),
        None if star is None else star.tobytes(),
    )
    # the entry holds its simulator (_Functions.simulator), so no other object takes its id
    return kept(_BUILT, key, lambda: _Functions(problem, fast=fast), FUNCTIONS_KEPT)


def _sign_ascent(
    problem: WorstCaseProblem,
    tracker: Tracker,
    fun: _Functions,
    d0: np.ndarray,
    pick: np.ndarray,
    max_iter: int,
) -> dict[str, Any]:
    d = d0.copy()
    J, g = fun.evaluate(problem, tracker, d, pick)
    iterations = 0
    for _ in range(max_iter):
        target = np.where(g != 0, problem.dbar * np.sign(g), d)
        if np.array_equal(target, d):
            break
        alpha, accepted = 1.0, False
        while alpha >= 1 / 16:
            trial = d + alpha * (target - d)
            Jt, gt = fun.evaluate(problem, tracker, trial, pick)
            if Jt > J * (1 + 1e-12) + 1e-300:
                d, J, g, accepted = trial, Jt, gt, True
                break
            alpha /= 2
        iterations += 1
        if not accepted:
            break
    return {"solver": "sign", "iterations": iterations, "target": J}


def _exact_linear(problem: WorstCaseProblem, tracker: Tracker, lin: LinearLoop) -> SearchOutcome:
    """The worst signal of the verified-linear loop *lin* (peak or final value, only
    ``|d| <= dbar``): ``dbar sign(g)`` from the exact cell coefficients of ``y(T)`` (the grid
    divides the horizon, so they are the problem's cells), simulated once."""
    _, sign = l1_grid(lin, horizon=problem.horizon, grid=problem.grid)
    interrupted = False
    try:
        target = tracker.evaluate(problem.dbar * np.where(sign != 0, sign, 1.0))
    except BudgetExhausted:
        target = math.nan
    except KeyboardInterrupt:
        interrupted, target = True, math.nan
    info = {
        "solver": "exact_linear",
        "iterations": 0,
        "target": target,
        "target_time_s": float(problem.times[-1]),
        "best_so_far": tracker.best_value,
    }
    return SearchOutcome.from_tracker(
        "ocp",
        tracker,
        interrupted=interrupted,
        details={"solver": "exact_linear", "starts": [info]},
    )


def _ipopt(
    problem: WorstCaseProblem,
    tracker: Tracker,
    fun: _Functions,
    d0: np.ndarray,
    pick: np.ndarray,
    max_iter: int,
    *,
    affine: bool = False,
) -> dict[str, Any]:
    J0, g0 = fun.evaluate(problem, tracker, d0, pick)
    scale = 1.0 / max(problem.dbar * float(np.abs(g0).sum()), 1e-300)
    d = fun.d
    cons, lbg, ubg = [], [], []
    if problem.rate_bound is not None:
        step = problem.rate_bound * problem.grid
        cons.append(d[1:] - d[:-1])
        lbg += [-step] * (problem.n_cells - 1)
        ubg += [step] * (problem.n_cells - 1)
    if problem.energy_bound is not None:
        cons.append(problem.grid * ca.sumsqr(d))
        lbg.append(-math.inf)
        ubg.append(problem.energy_bound)
    exact = problem.linear and problem.objective in ("peak", "final")
    opts: dict[str, Any] = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 500 if affine else max(1, max_iter),  # affine iterations are free
        "ipopt.tol": 1e-10,
        "ipopt.hessian_approximation": "exact" if exact else "limited-memory",
    }
    if exact:  # y(t_k) of a linear loop is linear in d: its (zero) Hessian is evaluated once
        opts["ipopt.hessian_constant"] = "yes"
        opts["ipopt.jac_c_constant"] = "yes"
    if affine:
        # verified linear loop: y(t_k) = J(d0) + g0 . (d - d0) exactly (superposition), with g0
        # the integrator's exact adjoint gradient; the same NLP, its Hessian structurally zero
        target = float(J0) + ca.dot(ca.DM(g0), d - ca.DM(d0))
        nlp: dict[str, Any] = {"x": d, "f": -scale * target, "g": ca.vertcat(*cons)}
        solver = ca.nlpsol("wc_ipopt_affine", "ipopt", nlp, opts)
        sol = solver(x0=d0, lbx=-problem.dbar, ubx=problem.dbar, lbg=lbg, ubg=ubg)
    else:
        nlp = {"x": d, "p": fun.pick, "f": -scale * fun.J, "g": ca.vertcat(*cons)}
        solver = ca.nlpsol("wc_ipopt", "ipopt", nlp, opts)
        sol = solver(x0=d0, p=pick, lbx=-problem.dbar, ubx=problem.dbar, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    calls = [stats.get(f"n_call_nlp_{k}", 0) for k in ("f", "grad_f", "hess_l")]
    if not affine:  # the affine model's evaluations cost no simulation
        tracker.simulations += int(calls[0] + calls[1] + calls[2])
        tracker.gradients += int(calls[1] + calls[2])
    d_opt = problem.project(np.array(sol["x"]).ravel())
    if not problem.constrained:
        # interior-point iterates stop just inside the box: put the values IPOPT left within its
        # tolerance of a bound on the bound (the LP's vertex), so a bang-bang signal is one exactly
        near = np.abs(np.abs(d_opt) - problem.dbar) <= 1e-6 * problem.dbar
        d_opt[near] = problem.dbar * np.sign(d_opt[near])
    tracker.simulations += 1  # the solution's response, simulated even past the budget
    value = problem.value(problem.simulate(d_opt))
    tracker.offer(d_opt, value)
    return {
        "solver": "ipopt",
        "hessian": "exact" if exact else "limited-memory",
        "objective": "affine (verified linear loop)" if affine else "single shooting",
        "iterations": int(stats.get("iter_count", 0)),
        "ipopt_evaluations": {"f": calls[0], "grad_f": calls[1], "hess_l": calls[2]},
        "status": str(stats.get("return_status", "")),
        "value": value,
    }


def solve_ocp(
    problem: WorstCaseProblem,
    *,
    budget: int,
    starts: int = 3,
    solver: str = "auto",
    seed: int = 0,
    progress: Any = None,
) -> SearchOutcome:
    """Multi-start gradient search; see the module docstring.

    Parameters
    ----------
    problem : WorstCaseProblem
    budget : int
        Simulations allowed (each gradient costs one forward simulation plus one adjoint sweep).
    starts : int
        Number of starts (initial signals and candidate times).
    solver : {"auto", "ipopt", "sign"}
    seed : int
        Seed of the random initial signals.
    progress : workbench.runtime.progress.Progress, optional

    Returns
    -------
    SearchOutcome
        Interrupted (KeyboardInterrupt) searches return the best signal found so far.
    """
    tracker = Tracker(problem, budget, progress=progress)
    use = solver
    if use == "auto":
        smooth_linear = problem.linear and problem.objective in ("peak", "final")
        lin = linearise(problem.loop) if smooth_linear and not problem.constrained else None
        if lin is not None:  # a linear target over a box: its optimum is a vertex, computed
            return _exact_linear(problem, tracker, lin)
        use = "ipopt" if (smooth_linear or problem.constrained) else "sign"
    if use == "sign" and problem.constrained:
        use = "ipopt"  # the bang-bang update ignores rate and energy bounds
    runs: list[dict[str, Any]] = []
    interrupted = False
    used_targets: set[int] = set()
    try:
        exact = use == "ipopt" and problem.linear and problem.objective in ("peak", "final")
        affine = exact and linearise(problem.loop) is not None
        fun = _functions(problem, fast=not exact or affine)
        if problem.objective == "drift":
            # d = 0 is a stationary point of the drift (its gradient vanishes there), and the
            # estimates at rest may already be the farthest from the reference: count it
            tracker.evaluate(np.zeros(problem.n_cells))
        for i, d0 in enumerate(_starts(problem, starts, seed)):
            if tracker.remaining <= 1:
                break
            index = problem.n_steps - 1
            if problem.objective == "peak" and i > 0 and tracker.best_d is not None:
                with deferred_interrupt():
                    best = problem.simulate(tracker.best_d)
                tracker.simulations += 1
                index = problem.peak_index(best)
            if index in used_targets and problem.linear and problem.objective != "energy":
                continue  # a linear target is an LP, already solved to its global optimum
            used_targets.add(index)
            per_start = max(2, tracker.remaining // max(1, starts - i))
            pick = _pick(problem, index)
            if use == "sign":
                info = _sign_ascent(problem, tracker, fun, d0, pick, per_start)
            else:
                info = _ipopt(
                    problem, tracker, fun, d0, pick, max(1, per_start // 3), affine=affine
                )
            info["target_time_s"] = float(problem.times[index])
            info["best_so_far"] = tracker.best_value
            runs.append(info)
    except BudgetExhausted:
        pass
    except KeyboardInterrupt:
        interrupted = True
    return SearchOutcome.from_tracker(
        "ocp", tracker, interrupted=interrupted, details={"solver": use, "starts": runs}
    )
