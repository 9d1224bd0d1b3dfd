"""Fixed-step RK4 (``mapaccum``, optionally compiled) and adaptive CVODES simulators of a loop.

Both return a CasADi Function with the same interface:

``sim(x0, d, r, on) -> (x, y, u, tip)``

* ``x0``: ``nx x 1`` initial state; ``d``, ``r``, ``on``: ``1 x n_steps``, held constant over
  each step :math:`[t_k, t_k + h)` (zero-order hold);
* ``x``: ``nx x n_steps``, the state after each step, :math:`x(t_{k+1})`;
* ``y``, ``u``, ``tip``: ``1 x n_steps``, the loop's outputs at :math:`x(t_{k+1})` with the
  inputs of step ``k`` (left limits at :math:`t_{k+1}`).

:func:`rk4_simulator` is differentiable (the worst-case search takes gradients through it); with
``jit=True`` it is compiled to C through :func:`workbench.sim.jit.compiled` (first derivatives
compiled too) and falls back to CasADi's virtual machine when no compiler is present.

:func:`cvodes_simulator` integrates the same right-hand side with CVODES (BDF, Newton), restarted
at every step because the held inputs may jump there; tolerances ``rtol``/``atol`` (defaults
1e-12/1e-14: restarted 1000 times a second, looser tolerances accumulate, 1e-10 gave 3e-7).
With the defaults both agree with scipy's DOP853 (rtol 1e-12) on the paper's loop over 3 s to
about 1e-9 of each state's range (RK4 at ``h = 1e-3``: local error :math:`O(h^5)`); the tests
in ``tests/test_simulate.py`` hold both to 1e-8.
"""

from __future__ import annotations

import casadi as ca

from workbench.control.loop import ClosedLoop
from workbench.errors import ParameterError
from workbench.sim.jit import compiled, compiled_scan
from workbench.sim.jit_lanes import compiled_scan_lanes


def _check(dt: float, n_steps: int) -> None:
    if not (isinstance(dt, int | float) and dt > 0 and dt == dt and dt != float("inf")):
        raise ParameterError(f"dt must be a finite number > 0, got {dt!r}")
    if not isinstance(n_steps, int) or isinstance(n_steps, bool) or n_steps < 1:
        raise ParameterError(f"n_steps must be an integer >= 1, got {n_steps!r}")


def rk4_step(loop: ClosedLoop, dt: float) -> ca.Function:
    """One classical RK4 step ``step(x, d, r, on) -> (x_next, y, u, tip)`` with held inputs.

    .. math::

        k_1 = f(x), \\; k_2 = f(x + \\tfrac h2 k_1), \\; k_3 = f(x + \\tfrac h2 k_2), \\;
        k_4 = f(x + h k_3), \\qquad x^+ = x + \\tfrac h6 (k_1 + 2k_2 + 2k_3 + k_4)
    """
    _check(dt, 1)
    f = loop.rhs
    x = ca.SX.sym("x", loop.n_states)
    d, r, on = ca.SX.sym("d"), ca.SX.sym("r"), ca.SX.sym("on")

    def rate(state: ca.SX) -> ca.SX:
        return f(state, d, r, on)[0]

    k1 = rate(x)
    k2 = rate(x + dt / 2 * k1)
    k3 = rate(x + dt / 2 * k2)
    k4 = rate(x + dt * k3)
    xn = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    _, y, u, tip = f(xn, d, r, on)
    return ca.Function(
        "rk4_step", [x, d, r, on], [xn, y, u, tip], ["x", "d", "r", "on"], ["xf", "y", "u", "tip"]
    )


def _accumulate(step: ca.Function, n_steps: int, name: str) -> ca.Function:
    acc = step.mapaccum(n_steps)
    x0 = ca.MX.sym("x0", step.size1_in(0))
    d, r, on = (ca.MX.sym(s, 1, n_steps) for s in ("d", "r", "on"))
    outs = acc(x0, d, r, on)
    return ca.Function(
        name, [x0, d, r, on], list(outs), ["x0", "d", "r", "on"], ["x", "y", "u", "tip"]
    )


def rk4_simulator(
    loop: ClosedLoop, *, dt: float, n_steps: int, jit: bool = False, jit_derivatives: bool = True
) -> ca.Function:
    """RK4 over ``n_steps`` steps of ``dt``, built with ``mapaccum``; see the module docstring.

    Parameters
    ----------
    loop
        The closed loop.
    dt
        Step (s), > 0.
    n_steps
        Number of steps, >= 1.
    jit
        Compile to C (cached in the workbench's cache folder; falls back cleanly).
    jit_derivatives
        With ``jit``, also compile the first forward/reverse derivatives (needed for gradients
        through the compiled Function; plain simulation does not need them).
    """
    _check(dt, n_steps)
    name = f"rk4_{loop.rhs.name()}_{n_steps}"
    sim = _accumulate(rk4_step(loop, dt), n_steps, name)
    return compiled(sim, derivatives=jit_derivatives) if jit else sim


def cvodes_simulator(
    loop: ClosedLoop, *, dt: float, n_steps: int, rtol: float = 1e-12, atol: float = 1e-14
) -> ca.Function:
    """CVODES over ``n_steps`` steps of ``dt`` (restarted each step); same interface as RK4."""
    _check(dt, n_steps)
    x = ca.MX.sym("x", loop.n_states)
    p = ca.MX.sym("p", 3)
    xdot = loop.rhs(x, p[0], p[1], p[2])[0]
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    integ = ca.integrator("cvodes_step", "cvodes", {"x": x, "p": p, "ode": xdot}, 0.0, dt, opts)
    xs = ca.MX.sym("x", loop.n_states)
    d, r, on = ca.MX.sym("d"), ca.MX.sym("r"), ca.MX.sym("on")
    xn = integ(x0=xs, p=ca.vertcat(d, r, on))["xf"]
    _, y, u, tip = loop.rhs(xn, d, r, on)
    step = ca.Function("cv_step", [xs, d, r, on], [xn, y, u, tip])
    return _accumulate(step, n_steps, f"cvodes_{loop.rhs.name()}_{n_steps}")


def _summary_parts(
    loop: ClosedLoop, dt: float, prefix: str
) -> tuple[ca.Function, ca.Function, ca.Function]:
    """``init(x0, p0) -> z``, ``step(z, p, p_next) -> z``, ``final(z) -> (x, acc)``.

    ``z = [x; k1; acc]`` carries the first RK4 stage :math:`f(x_k, p_k)` of the coming step: it
    is evaluated at the end of the previous step, beside the outputs ``u``, ``tip`` at
    :math:`x_{k+1}`, so the two share their subexpressions (the SMC's ``tanh``) under CSE and
    a step costs four evaluations of the loop's right-hand side instead of five. ``p`` is the
    column ``(d, r, on, after)`` of the step. The same operations as :func:`rk4_step`, so the
    same numbers.
    """
    f, nx = loop.rhs, loop.n_states
    z = ca.SX.sym("z", 2 * nx + 5)
    p, pn = ca.SX.sym("p", 4), ca.SX.sym("p_next", 4)
    x, k1, acc = z[:nx], z[nx : 2 * nx], z[2 * nx :]
    d, r, on, after = (p[i] for i in range(4))

    def rate(state: ca.SX) -> ca.SX:
        return f(state, d, r, on)[0]

    k2 = rate(x + dt / 2 * k1)
    k3 = rate(x + dt / 2 * k2)
    k4 = rate(x + dt * k3)
    xn = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    _, _, u, tip = f(xn, d, r, on)
    k1n = f(xn, pn[0], pn[1], pn[2])[0]
    acc_n = ca.vertcat(
        acc[0] + tip**2,
        acc[1] + after * tip**2,
        ca.fmax(acc[2], ca.fabs(tip)),
        acc[3] + u**2,
        ca.fmax(acc[4], ca.fabs(u)),
    )
    step = ca.Function(f"{prefix}_step", [z, p, pn], [ca.vertcat(xn, k1n, acc_n)], {"cse": True})
    x0, p0 = ca.SX.sym("x0", nx), ca.SX.sym("p0", 4)
    k10 = f(x0, p0[0], p0[1], p0[2])[0]
    init = ca.Function(f"{prefix}_init", [x0, p0], [ca.vertcat(x0, k10, ca.SX.zeros(5))])
    final = ca.Function(f"{prefix}_final", [z], [x, acc])
    return init, step, final


def rk4_summary_simulator(
    loop: ClosedLoop, *, dt: float, n_steps: int, jit: bool = False
) -> ca.Function:
    """RK4 that returns only the final state and running sums, for Monte Carlo.

    ``summary(x0, d, r, on, after) -> (x_final, acc)`` with inputs as for :func:`rk4_simulator`
    plus ``after`` (``1 x n_steps``, weight 0/1 of the sample after each step), and

    .. math::

        acc = \\Big[\\sum_k tip_k^2,\\; \\sum_k after_k\\, tip_k^2,\\; \\max_k |tip_k|,\\;
        \\sum_k u_k^2,\\; \\max_k |u_k|\\Big]

    over the samples after each step. No per-step state history is kept: with ``jit`` the steps
    run in one compiled C loop (:func:`workbench.sim.jit.compiled_scan`); otherwise, and as the
    fallback, as blocks inside blocks (``mapaccum`` of a ``mapaccum``) in CasADi's virtual
    machine, so memory stays small for thousands of runs either way.
    """
    _check(dt, n_steps)
    nx = loop.n_states
    name = f"rk4sum_{loop.rhs.name()}_{n_steps}"
    init, step, final = _summary_parts(loop, dt, name)
    names_in, names_out = ["x0", "d", "r", "on", "after"], ["x_final", "acc"]
    if jit:
        fast = compiled_scan(name, init, step, final, n_steps, names_in, names_out)
        if fast is not None:
            return fast
    nz = 2 * nx + 5
    block = next(b for b in range(min(256, n_steps), 0, -1) if n_steps % b == 0)
    inner = step.mapaccum(block)
    zs = ca.MX.sym("z", nz)
    ps, pns = ca.MX.sym("p", 4, block), ca.MX.sym("p_next", 4, block)
    blk = ca.Function("rk4_block", [zs, ps, pns], [inner(zs, ps, pns)[:, -1]])
    outer = blk.mapaccum(n_steps // block)
    x0 = ca.MX.sym("x0", nx)
    rows = [ca.MX.sym(s, 1, n_steps) for s in names_in[1:]]
    ps_all = ca.vertcat(*rows)
    pns_all = ca.horzcat(ps_all[:, 1:], ps_all[:, -1]) if n_steps > 1 else ps_all
    z0 = init(x0, ps_all[:, 0])
    xf, acc = final(outer(z0, ps_all, pns_all)[:, -1])
    return ca.Function(name, [x0, *rows], [xf, acc], names_in, names_out)


def rk4_summary_lanes(
    loop: ClosedLoop, *, dt: float, n_steps: int, lanes: int
) -> ca.Function | None:
    """:func:`rk4_summary_simulator` (compiled) for ``lanes`` runs in lockstep, or None.

    ``summary(x0, d, r, on, after) -> (x_final, acc)`` with ``x0``: ``nx x lanes``, the row
    inputs ``n_steps x lanes`` and the outputs ``nx x lanes``, ``5 x lanes``: column ``q`` is
    run ``q``, with exactly the numbers of :func:`rk4_summary_simulator`
    (:func:`workbench.sim.jit_lanes.compiled_scan_lanes`). None when it cannot be compiled; use
    :func:`rk4_summary_simulator` then.
    """
    _check(dt, n_steps)
    name = f"rk4sum_{loop.rhs.name()}_{n_steps}"
    init, step, final = _summary_parts(loop, dt, name)
    return compiled_scan_lanes(
        f"{name}_x{lanes}",
        init,
        step,
        final,
        n_steps,
        lanes,
        ["x0", "d", "r", "on", "after"],
        ["x_final", "acc"],
    )
