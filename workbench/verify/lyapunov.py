r"""The Lyapunov function of eq 25 along disturbance-free closed-loop trajectories.

The closed loop is written here from eqs 11, 15-17 and 30-31 alone, in the original
coordinates (independent of :mod:`workbench.control.loop` and of the error model):

.. math::

    \dot x_p = A_p x_p + B_p u_p,\quad y_p = C_p^T x_p,\quad
    \dot w_1 = F w_1 + g u_p,\quad \dot w_2 = F w_2 + g y_p,\quad
    \dot\varphi = -p_0 \varphi + w,\\
    \dot\theta = -\Gamma e_1 \varphi\, \mathrm{sgn}(\rho^*),\quad
    u_p = \theta^T w - \varphi^T\Gamma\varphi\, e_1 \mathrm{sgn}(\rho^*),\quad
    \dot Y_m = A_c Y_m + \bar B_c r,\quad e_1 = y_p - C_c^T Y_m,

with :math:`w = [w_1, w_2, y_p, r]`. ``Y_m`` is the matched closed loop (:math:`\theta = \theta^*`),
a non-minimal realisation of :math:`W_m` whose output is :math:`y_m`. The error coordinates of
eqs 22-24 are :math:`e = Y_c - Y_m`, :math:`\bar e = e - \bar B_c \rho^* \tilde\theta^T\varphi`
and eq 25 gives :math:`V = \bar e^T P_c \bar e/2 + |\rho^*|\tilde\theta^T\Gamma^{-1}\tilde\theta/2`.
:math:`\dot V = \nabla V \cdot f` is evaluated symbolically (CasADi) at every sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.control.matching import ErrorModel
from workbench.plant.model import Plant


@dataclass(frozen=True, eq=False)
class LyapunovTrace:
    """Samples of one trajectory: time, V, dV/dt, its scale, and the error-model residuals."""

    name: str
    t: np.ndarray
    V: np.ndarray
    Vdot: np.ndarray
    Vdot_scale: np.ndarray
    Vdot_model: np.ndarray
    ebar_residual: np.ndarray
    ebar_residual_printed: np.ndarray
    e1_residual: np.ndarray
    e1: np.ndarray
    up_residual: np.ndarray
    Vdot_eq27_printed: np.ndarray
    Vdot_eq27_derived: np.ndarray


def _closed_loop(
    plant: Plant, em: ErrorModel, gamma: np.ndarray
) -> tuple[ca.SX, ca.SX, ca.SX, dict[str, ca.SX]]:
    n = em.n
    m = n - 1
    nc = em.A_c.shape[0]
    x = ca.SX.sym("x", n + 2 * m + 4 * n + nc)
    r = ca.SX.sym("r")
    i = 0
    parts = {}
    for name, size in (("xp", n), ("w1", m), ("w2", m), ("phi", 2 * n), ("theta", 2 * n)):
        parts[name] = x[i : i + size]
        i += size
    parts["Ym"] = x[i : i + nc]
    A_p, B_p = ca.DM(plant.A), ca.DM(np.asarray(plant.B_u, float).reshape(-1, 1))
    C_p = ca.DM(np.asarray(plant.C, float).reshape(1, -1))
    F, g = ca.DM(em.F), ca.DM(em.g)
    G = ca.DM(np.diag(gamma))
    sgn = float(em.sign_rho)
    xp, w1, w2, phi, th, Ym = (parts[k] for k in ("xp", "w1", "w2", "phi", "theta", "Ym"))
    y = ca.mtimes(C_p, xp)
    w = ca.vertcat(w1, w2, y, r)
    e1 = y - ca.mtimes(ca.DM(em.C_c.T), Ym)
    thdot = -sgn * e1 * ca.mtimes(G, phi)
    u = ca.dot(th, w) + ca.dot(thdot, phi)
    xdot = ca.vertcat(
        ca.mtimes(A_p, xp) + B_p * u,
        ca.mtimes(F, w1) + g * u,
        ca.mtimes(F, w2) + g * y,
        -em.p0 * phi + w,
        thdot,
        ca.mtimes(ca.DM(em.A_c), Ym) + ca.DM(em.Bbar_c) * r,
    )
    parts.update({"y": y, "w": w, "e1": e1, "u": u})
    return x, r, xdot, parts


def lyapunov_functions(
    plant: Plant, em: ErrorModel, gamma: np.ndarray, P: np.ndarray
) -> tuple[ca.Function, ca.Function, int]:
    """RK4 ``step(x, r0, r1, dt) -> x+``, ``check(x, r, rdot) -> (V, Vdot, ...)``, state size."""
    x, r, xdot, p = _closed_loop(plant, em, gamma)
    theta_t = p["theta"] - ca.DM(em.theta_star)
    Yc = ca.vertcat(p["xp"], p["w1"], p["w2"])
    e = Yc - p["Ym"]
    v = em.rho_star * ca.dot(theta_t, p["phi"])
    ebar = e - ca.DM(em.Bbar_c) * v
    ebar_pr = e - ca.DM(em.Bbar_c_printed) * v
    Pd = ca.DM(0.5 * (P + P.T))
    Gi = ca.DM(np.diag(1.0 / gamma))
    V1 = 0.5 * ca.mtimes([ebar.T, Pd, ebar])
    V2 = 0.5 * abs(em.rho_star) * ca.mtimes([theta_t.T, Gi, theta_t])
    rdot = ca.SX.sym("rdot")

    # time derivatives along f: d/dt q(x, r) = (dq/dx) f + (dq/dr) rdot
    def ddt(q: ca.SX) -> ca.SX:
        return ca.jtimes(q, x, xdot) + ca.jacobian(q, r) * rdot

    V1dot, V2dot = ddt(V1), ddt(V2)
    Ac, B1 = ca.DM(em.A_c), ca.DM(em.B_1)
    model = ca.mtimes(Ac, ebar) + B1 * v
    res = ddt(ebar) - model
    res_pr = ddt(ebar_pr) - (ca.mtimes(Ac, ebar_pr) + ca.DM(em.B_1_printed) * v)
    L = Pd @ Ac + Ac.T @ Pd
    Vdot_model = 0.5 * ca.mtimes([ebar.T, L, ebar])
    # eq 27 as printed: -e'Qe/2 - e' P Bbar rho* th~'phi + th~' G^-1 th~dot |rho*|
    eq27_printed = Vdot_model - ca.mtimes([ebar.T, Pd, ca.DM(em.Bbar_c)]) * v + V2dot
    eq27_derived = Vdot_model + ca.mtimes([ebar.T, Pd, B1]) * v + V2dot
    scale = ca.fabs(V1dot) + ca.fabs(V2dot) + ca.fabs(Vdot_model) + 1e-300
    size = ca.norm_2(ddt(ebar)) + ca.norm_2(model) + 1e-300
    size_pr = ca.norm_2(ddt(ebar_pr)) + 1e-300
    e1_res = p["e1"] - ca.mtimes(ca.DM(em.C_c.T), ebar)
    th_phi = ca.dot(p["theta"], p["phi"])
    up_res = ddt(th_phi) + em.p0 * th_phi - p["u"]
    check = ca.Function(
        "lyapunov_check",
        [x, r, rdot],
        [
            V1 + V2,
            V1dot + V2dot,
            scale,
            Vdot_model,
            ca.norm_2(res) / size,
            ca.norm_2(res_pr) / size_pr,
            e1_res,
            p["e1"],
            up_res / (ca.fabs(p["u"]) + 1e-300),
            eq27_printed,
            eq27_derived,
        ],
        ["x", "r", "rdot"],
        [
            "V",
            "Vdot",
            "scale",
            "Vdot_model",
            "res",
            "res_printed",
            "e1_res",
            "e1",
            "up_res",
            "eq27_printed",
            "eq27_derived",
        ],
    )
    f = ca.Function("f", [x, r], [xdot])
    r0, r1, h = ca.SX.sym("r0"), ca.SX.sym("r1"), ca.SX.sym("h")
    rm = 0.5 * (r0 + r1)
    k1 = f(x, r0)
    k2 = f(x + 0.5 * h * k1, rm)
    k3 = f(x + 0.5 * h * k2, rm)
    k4 = f(x + h * k3, r1)
    step = ca.Function("rk4", [x, r0, r1, h], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    return step, check, int(x.numel())


def initial_state(plant: Plant, em: ErrorModel, theta0: np.ndarray, y0: float) -> np.ndarray:
    """Plant at rest but displaced so that ``y_p(0) = y0``; filters and Y_m at zero."""
    n, nc = em.n, em.A_c.shape[0]
    x0 = np.zeros(n + 2 * (n - 1) + 4 * n + nc)
    C = np.asarray(plant.C, float).ravel()
    j = int(np.argmax(np.abs(C)))
    x0[j] = y0 / C[j]
    x0[n + 2 * (n - 1) + 2 * n : n + 2 * (n - 1) + 4 * n] = theta0
    return x0


def trace(
    plant: Plant,
    em: ErrorModel,
    *,
    gamma: np.ndarray,
    P: np.ndarray,
    theta0: np.ndarray,
    y0: float,
    reference: tuple[float, float],
    duration: float,
    dt: float,
    every: int = 10,
    name: str = "",
    functions: tuple[ca.Function, ca.Function, int] | None = None,
    accumulated: ca.Function | None = None,
) -> LyapunovTrace:
    """Simulate (RK4, step ``dt``) and sample V, dV/dt and the residuals every ``every`` steps.

    ``reference = (amplitude, frequency_hz)``: :math:`r = a \\sin(2\\pi f t)` (``f = 0``: a step
    of height ``a``). ``functions``: the result of :func:`lyapunov_functions` to reuse;
    ``accumulated``: ``step.mapaccum(steps)`` of its step, to reuse (building it is slow).
    """
    step, check, _ = functions or lyapunov_functions(plant, em, np.asarray(gamma, float), P)
    steps = int(round(duration / dt))
    amp, freq = reference
    t = np.arange(steps + 1) * dt
    if freq > 0:
        r = amp * np.sin(2 * np.pi * freq * t)
        rdot = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t)
    else:
        r, rdot = amp * np.ones_like(t), np.zeros_like(t)
    acc = accumulated if accumulated is not None else step.mapaccum("sim", steps)
    X = np.asarray(acc(initial_state(plant, em, theta0, y0), r[:-1], r[1:], dt))
    X = np.hstack([initial_state(plant, em, theta0, y0).reshape(-1, 1), X])[:, ::every]
    ts, rs, rds = t[::every], r[::every], rdot[::every]
    ev = check.map(X.shape[1])
    out = [np.asarray(o).ravel() for o in ev(X, rs.reshape(1, -1), rds.reshape(1, -1))]
    return LyapunovTrace(name, ts, *out)


def cross_check(
    study: Any,
    plant: Plant,
    em: ErrorModel,
    functions: tuple[ca.Function, ca.Function, int],
    *,
    duration: float = 2.0,
    dt: float = 1e-3,
) -> dict[str, Any] | None:
    """Same initial state through :func:`workbench.control.loop.build_closed_loop` ("mrac").

    Both loops are integrated with RK4 (``r = 0``, ``d = 0``, control on); returns the largest
    deviation of ``y_p`` and ``theta`` relative to their size.
    """
    from workbench.control.loop import build_closed_loop

    loop = build_closed_loop(study, controller="mrac", plant=plant)
    step, _, _ = functions
    n = plant.n_states
    theta0 = np.asarray(study.mrac.theta0, float)
    x_mine = initial_state(plant, em, theta0, 1.0)
    x_other = np.zeros(loop.n_states)
    x_other[:n] = x_mine[:n]
    idx = [loop.index(f"theta_{i + 1}") for i in range(len(theta0))]
    x_other[idx] = theta0
    xs = ca.SX.sym("x", loop.n_states)
    f = ca.Function("f", [xs], [loop.rhs(xs, 0.0, 0.0, 1.0)[0]])
    k1 = f(xs)
    k2 = f(xs + dt / 2 * k1)
    k3 = f(xs + dt / 2 * k2)
    k4 = f(xs + dt * k3)
    other = ca.Function("rk4", [xs], [xs + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    steps = int(round(duration / dt))
    X_other = np.asarray(other.mapaccum("o", steps)(x_other))
    zeros = np.zeros(steps)
    X_mine = np.asarray(step.mapaccum("m", steps)(x_mine, zeros, zeros, dt))
    C = np.asarray(plant.C, float).reshape(1, -1)
    y_mine, y_other = C @ X_mine[:n], C @ X_other[:n]
    j = n + 2 * (em.n - 1) + 2 * em.n
    th_mine, th_other = X_mine[j : j + 2 * em.n], X_other[idx]
    return {
        "duration_s": duration,
        "max_rel_dev_y": float(np.max(np.abs(y_mine - y_other)) / np.max(np.abs(y_other))),
        "max_rel_dev_theta": float(np.max(np.abs(th_mine - th_other)) / np.max(np.abs(th_other))),
    }
