"""Fixed-step RK4 (``mapaccum``, optionally compiled) and adaptive CVODES simulators of a loop.

Both return a CasADi Function with the same interface:

``sim(x0, d, r, on) -> (x, y, u, tip)``

* ``x0``: ``nx x 1`` initial state; ``d``, ``r``, ``on``: ``1 x n_steps``, held constant over
  each step :math:`[t_k, t_k + h)` (zero-order hold);
* ``x``: ``nx x n_steps``, the state after each step, :math:`x(t_{k+1})`;
* ``y``, ``u``, ``tip``: ``1 x n_steps``, the loop's outputs at :math:`x(t_{k+1})` with the
  inputs of step ``k`` (left limits at :math:`t_{k+1}`).

:func:`rk4_simulator` is differentiable (the worst-case search takes gradients through it); with
``jit=True`` it is compiled to C through :func:`workbench.sim.jit.index.compiled_known` (first
derivatives compiled too; a library compiled before, by any process, is found without building
the ``mapaccum`` again) and falls back to CasADi's virtual machine when no compiler is present.

:func:`cvodes_simulator` integrates the same right-hand side with CVODES (BDF, Newton), restarted
at every step because the held inputs may jump there; tolerances ``rtol``/``atol`` (defaults
1e-12/1e-14: restarted 1000 times a second, looser tolerances accumulate, 1e-10 gave 3e-7).
With the defaults both agree with scipy's DOP853 (rtol 1e-12) on the paper's loop over 3 s to
about 1e-9 of each state's range (RK4 at ``h = 1e-3``: local error :math:`O(h^5)`); the tests
in ``tests/test_simulate.py`` hold both to 1e-8.

Each CVODES step is capped at :func:`cvodes_step_limit` internal steps (``max_num_steps``): the
steps CVODES needs, restarted every ``dt``, on a harmonic oscillator at RK4's stability limit
:math:`\\omega\\, dt =` :data:`RK4_LIMIT`, the fastest dynamics the study's step claims to
resolve. A loop that needs more has become stiffer than ``dt`` resolves (a large adaptation
gain, for instance) and fails with ``CV_TOO_MUCH_WORK`` within that step instead of grinding
through the horizon; the total work of a run is thus at most ``n_steps`` times the cap.

Every simulator is built once per process and key, then reused (:mod:`workbench.sim.reuse`):
the key is the builder, the loop's serialised right-hand side, ``dt``, ``n_steps`` and every
option the build reads (the CVODES tolerances, step limit and divergence threshold; with ``jit``
the derivatives flag, the compiler and the library folder). :func:`rk4_step` and the parts it is
built from are cheap and not kept.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import casadi as ca
import numpy as np

from workbench.control.loop import ClosedLoop
from workbench.errors import ParameterError
from workbench.sim import reuse
from workbench.sim.jit import compile as jit
from workbench.sim.jit.compile import compiled, environment, last_status, reused
from workbench.sim.jit.index import compiled_known
from workbench.sim.jit.lanes import compiled_scan_lanes
from workbench.sim.jit.scan import compiled_scan

T = TypeVar("T")

#: |lambda h| below RK4's stability boundary on the imaginary axis (2.83); the fastest dynamics a
#: step h resolves.
RK4_LIMIT = 2.5
#: Restarts of the reference oscillator in :func:`cvodes_step_limit` (a period is 2.5 steps at
#: the limit, so these cover every phase a few times).
_LIMIT_RESTARTS = 8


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


def evaluate(f: ca.Function, *args: Any) -> list[np.ndarray]:
    """``[np.asarray(v) for v in f(*args)]`` without CasADi's conversion of its outputs.

    Converting a ``DM`` to numpy builds a Python list of its elements first: for the
    ``14 x 40000`` states of a 40 s run that takes longer than the compiled run itself. The
    outputs are written straight into numpy arrays through :meth:`casadi.Function.buffer`
    instead (same numbers, bit for bit). A scalar argument is repeated over its input's shape.
    Functions with a sparse input or output, and arguments of another size, are called the
    usual way (so CasADi reports a mismatch as it always does).
    """
    values = [np.asarray(a, float) for a in args]
    shapes = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    if (
        len(values) != f.n_in()
        or not all(f.sparsity_in(i).is_dense() for i in range(f.n_in()))
        or not all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
        or not all(a.size in (1, m * n) for a, (m, n) in zip(values, shapes, strict=True))
    ):
        return [np.asarray(v) for v in f.call(list(args))]
    ins = []
    for a, shape in zip(values, shapes, strict=True):
        full = np.full(shape, a.ravel()[0]) if a.size == 1 else np.reshape(a, shape)
        ins.append(np.ascontiguousarray(full.T))  # column-major, as CasADi reads it
    outs = [np.empty((f.size2_out(i), f.size1_out(i))) for i in range(f.n_out())]
    buffer, run = f.buffer()
    # CasADi's stubs list the byte size as an argument; its Python wrapper takes it from the view
    for i, a in enumerate(ins):
        buffer.set_arg(i, a.data)  # type: ignore[call-arg]
    for i, o in enumerate(outs):
        buffer.set_res(i, o.data)  # type: ignore[call-arg]
    run()
    return [o.T for o in outs]


def _compiled_reuse(kind: str, loop: ClosedLoop, build: Callable[[], T], **params: Any) -> T:
    """:func:`workbench.sim.reuse.cached` for a build that compiles C (or falls back).

    The key adds :func:`workbench.sim.jit.compile.environment`; a reuse sets
    :func:`workbench.sim.jit.compile.last_status` as a hit of the library cache would.
    """
    fresh: list[bool] = []

    def build_noting_status() -> tuple[T, str]:
        value = build()
        fresh.append(True)
        return value, last_status()

    value, status = reuse.cached(kind, loop, build_noting_status, **params, **environment())
    if not fresh:
        reused(status)
    return value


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
        With ``jit``, also compile the first reverse derivative (needed for gradients
        through the compiled Function; plain simulation does not need them).
    """
    _check(dt, n_steps)
    name = f"rk4_{loop.rhs.name()}_{n_steps}"

    if not jit:
        return reuse.cached(
            "rk4",
            loop,
            lambda: _accumulate(rk4_step(loop, dt), n_steps, name),
            dt=float(dt),
            n_steps=n_steps,
        )
    params = {"dt": float(dt), "n_steps": n_steps, "derivatives": jit_derivatives}

    def build() -> ca.Function:
        def vm() -> ca.Function:
            return rk4_simulator(loop, dt=dt, n_steps=n_steps)

        if not reuse.enabled():  # built afresh: found by its C code, as without the index
            return compiled(vm(), derivatives=jit_derivatives)
        key = f"{reuse.key('rk4_jit', loop, **params)}|{_builder_version()}"
        return compiled_known(name, key, vm, derivatives=jit_derivatives)

    return _compiled_reuse("rk4_jit", loop, build, **params)


@lru_cache(maxsize=1)
def _builder_version() -> str:
    """SHA-256 of the code that builds and compiles the simulators (this module and the JIT's).

    Part of the key of :func:`workbench.sim.jit.index.compiled_known`: an index entry written by
    other code is never taken for this code's simulator.
    """
    digest = hashlib.sha256()
    for module in (__file__, jit.__file__):
        digest.update(Path(module).read_bytes())
    return digest.hexdigest()


@lru_cache(maxsize=32)
def cvodes_step_limit(dt: float, rtol: float = 1e-12, atol: float = 1e-14) -> int:
    """Internal CVODES steps allowed within one restarted step *dt* (its ``max_num_steps``).

    The most steps CVODES (same tolerances, restarted every *dt*) takes over one step of
    :math:`\\dot x_1 = \\omega x_2, \\dot x_2 = -\\omega x_1` with :math:`\\omega\\, dt =`
    :data:`RK4_LIMIT`, over :data:`_LIMIT_RESTARTS` consecutive steps from ``(1, 0)``: the cost
    of the fastest dynamics that *dt* resolves (RK4 at *dt* is unstable beyond them). The
    paper's loops need about a tenth of it (20 to 36 steps at ``dt = 1 ms``; the limit is
    about 360 there).
    """
    _check(dt, 1)
    omega = RK4_LIMIT / dt
    x = ca.MX.sym("x", 2)
    ode = ca.vertcat(omega * x[1], -omega * x[0])
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000}
    integ = ca.integrator("cvodes_limit", "cvodes", {"x": x, "ode": ode}, 0.0, dt, opts)
    state, most = np.array([1.0, 0.0]), 0
    for _ in range(_LIMIT_RESTARTS):
        state = np.array(integ(x0=state)["xf"]).ravel()
        most = max(most, int(integ.stats()["nsteps"]))
    return most


def cvodes_simulator(
    loop: ClosedLoop,
    *,
    dt: float,
    n_steps: int,
    rtol: float = 1e-12,
    atol: float = 1e-14,
    divergence_threshold: float = 1e8,
) -> ca.Function:
    """CVODES over ``n_steps`` steps of ``dt`` (restarted each step); same interface as RK4.

    Once a state exceeds *divergence_threshold* in magnitude (or is NaN), the remaining
    steps return NaN without integrating: a diverging input ends quickly, with no warning per
    failed step on stderr, and is reported as diverged by the caller. A step that needs more
    than :func:`cvodes_step_limit` internal steps (a loop stiffer than *dt* resolves) makes the
    call raise a RuntimeError naming ``CV_TOO_MUCH_WORK``;
    :func:`workbench.sim.simulate.simulate_scenario` turns it into a ParameterError.
    """
    _check(dt, n_steps)
    opts = {
        "abstol": atol,
        "reltol": rtol,
        "max_num_steps": cvodes_step_limit(float(dt), rtol, atol),
        "disable_internal_warnings": True,
        "show_eval_warnings": False,
    }
    options = {k: opts[k] for k in ("abstol", "reltol", "max_num_steps")}
    return reuse.cached(
        "cvodes",
        loop,
        lambda: _cvodes_build(loop, dt, n_steps, opts, divergence_threshold),
        dt=float(dt),
        n_steps=n_steps,
        divergence_threshold=float(divergence_threshold),
        **options,
    )


def _cvodes_build(
    loop: ClosedLoop, dt: float, n_steps: int, opts: dict[str, Any], divergence_threshold: float
) -> ca.Function:
    """The Function of :func:`cvodes_simulator` with the CVODES options *opts*."""
    x = ca.MX.sym("x", loop.n_states)
    p = ca.MX.sym("p", 3)
    xdot = loop.rhs(x, p[0], p[1], p[2])[0]
    integ = ca.integrator("cvodes_step", "cvodes", {"x": x, "p": p, "ode": xdot}, 0.0, dt, opts)
    xs = ca.MX.sym("x", loop.n_states)
    d, r, on = ca.MX.sym("d"), ca.MX.sym("r"), ca.MX.sym("on")
    # every |x_i| below the threshold; False for NaN too (norm_inf skips NaN: 0 for all-NaN x)
    bounded = ca.sum1(ca.fabs(xs) < divergence_threshold) == loop.n_states
    nan = ca.DM.nan(loop.n_states, 1)
    xn = ca.if_else(bounded, integ(x0=xs, p=ca.vertcat(d, r, on))["xf"], nan, True)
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

    over the samples after each step. No per-step state history is kept: with ``jit`` the steps run
    in one compiled C loop (:func:`workbench.sim.jit.scan.compiled_scan`); otherwise, and as the
    fallback, as blocks inside blocks (``mapaccum`` of a ``mapaccum``) in CasADi's virtual machine,
    so memory stays small for thousands of runs either way.
    """
    _check(dt, n_steps)
    if not jit:
        return reuse.cached(
            "rk4_summary",
            loop,
            lambda: _summary_build(loop, dt, n_steps, jit=False),
            dt=float(dt),
            n_steps=n_steps,
        )
    return _compiled_reuse(
        "rk4_summary_jit",
        loop,
        lambda: _summary_build(loop, dt, n_steps, jit=True),
        dt=float(dt),
        n_steps=n_steps,
    )


def _summary_build(loop: ClosedLoop, dt: float, n_steps: int, *, jit: bool) -> ca.Function:
    """The Function of :func:`rk4_summary_simulator`, built afresh."""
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
    (:func:`workbench.sim.jit.lanes.compiled_scan_lanes`). None when it cannot be compiled; use
    :func:`rk4_summary_simulator` then.
    """
    _check(dt, n_steps)
    name = f"rk4sum_{loop.rhs.name()}_{n_steps}"

    def build() -> ca.Function | None:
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

    return _compiled_reuse(
        "rk4_summary_lanes", loop, build, dt=float(dt), n_steps=n_steps, lanes=lanes
    )
