"""The loop of eqs 11, 15-17 with theta frozen at theta*, simulated against W_m(s) r.

The loop is written from the plant and the filters alone (not from A_c): ``x_p' = A_p x_p +
B_p u``, ``w1' = F w1 + g u``, ``w2' = F w2 + g y_p``, ``u = theta*^T [w1; w2; y_p; r]``, RK4 in
CasADi; the reference model is simulated separately with :func:`scipy.signal.lsim`.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import scipy.signal as sig

from workbench.control.mrac import filter_realization
from workbench.plant.model import Plant
from workbench.study.model import Mrac


def matched_response(
    plant: Plant,
    mrac: Mrac,
    theta: np.ndarray,
    *,
    duration: float = 10.0,
    dt: float = 1e-3,
    frequency_hz: float = 0.7,
) -> dict[str, Any]:
    """Simulate ``r = step + sine`` through the frozen loop and through W_m; compare outputs.

    Returns ``max_abs_error``, ``max_abs_ym`` and ``rel_error`` (their ratio).
    """
    A_p = np.asarray(plant.A, float)
    B_p = np.asarray(plant.B_u, float).reshape(-1, 1)
    C_p = np.asarray(plant.C, float).reshape(1, -1)
    F, g = filter_realization(mrac.lambda_den)
    n, m = A_p.shape[0], F.shape[0]
    x = ca.SX.sym("x", n + 2 * m)
    r = ca.SX.sym("r")
    xp, w1, w2 = x[:n], x[n : n + m], x[n + m :]
    y = ca.mtimes(ca.DM(C_p), xp)
    u = ca.dot(ca.DM(theta), ca.vertcat(w1, w2, y, r))
    xdot = ca.vertcat(
        ca.mtimes(ca.DM(A_p), xp) + ca.DM(B_p) * u,
        ca.mtimes(ca.DM(F), w1) + ca.DM(g) * u,
        ca.mtimes(ca.DM(F), w2) + ca.DM(g) * y,
    )
    f = ca.Function("f", [x, r], [xdot, y])
    r0, r1, h = ca.SX.sym("r0"), ca.SX.sym("r1"), ca.SX.sym("h")
    rm = 0.5 * (r0 + r1)
    k1 = f(x, r0)[0]
    k2 = f(x + h / 2 * k1, rm)[0]
    k3 = f(x + h / 2 * k2, rm)[0]
    k4 = f(x + h * k3, r1)[0]
    x_next = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("step", [x, r0, r1, h], [x_next, f(x_next, r1)[1]])
    steps = int(round(duration / dt))
    t = np.arange(steps + 1) * dt
    ref = 1.0 + np.sin(2 * np.pi * frequency_hz * t)
    _, Y = step.mapaccum("sim", steps)(np.zeros(n + 2 * m), ref[:-1], ref[1:], dt)
    yp = np.concatenate([[0.0], np.asarray(Y).ravel()])
    _, ym, _ = sig.lsim((list(mrac.reference_num), list(mrac.reference_den)), ref, t)
    err = float(np.max(np.abs(yp - ym)))
    size = float(np.max(np.abs(ym)))
    return {
        "max_abs_error": err,
        "max_abs_ym": size,
        "rel_error": err / size,
        "duration_s": duration,
        "dt": dt,
        "reference": f"1 + sin(2 pi {frequency_hz} t)",
    }
