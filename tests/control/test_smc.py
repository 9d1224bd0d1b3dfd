"""Sliding-mode compensator: the printed law and the filtered differentiator's response."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy import signal as sps

from workbench.control.smc import filtered_derivative, sliding_surface, smc_control


def test_compensator_is_minus_eta_tanh_a_s() -> None:
    for e1, e1_dot in [(0.1, -2.0), (-3.0, 0.5), (0.0, 0.0)]:
        s = float(ca.evalf(sliding_surface(ca.DM(e1), ca.DM(e1_dot), 4.0)))
        assert s == pytest.approx(e1_dot + 4.0 * e1)
        u = float(ca.evalf(smc_control(ca.DM(s), 2.0, 0.5)))
        assert u == pytest.approx(-2.0 * np.tanh(0.5 * s), rel=1e-15, abs=0)


def test_filtered_differentiator_has_frequency_response_s_over_tau_s_plus_1() -> None:
    tau = 0.01
    e, z = ca.SX.sym("e"), ca.SX.sym("z")
    est, z_dot = filtered_derivative(e, z, tau)
    A = float(ca.evalf(ca.jacobian(z_dot, z)))
    B = float(ca.evalf(ca.jacobian(z_dot, e)))
    C = float(ca.evalf(ca.jacobian(est, z)))
    D = float(ca.evalf(ca.jacobian(est, e)))
    w = np.array([0.5, 10.0, 100.0, 1000.0])
    mine = C * B / (1j * w - A) + D
    _, ref = sps.freqs([1.0, 0.0], [tau, 1.0], worN=w)
    assert np.allclose(mine, ref, rtol=1e-12)
    # near the beam's first mode (10 rad/s): gain within 0.5 % of d/dt, phase lag atan(w tau)
    ratio = mine[1] / (1j * 10.0)
    assert abs(abs(ratio) - 1) < 5e-3
    assert np.angle(ratio) == pytest.approx(-np.arctan(10.0 * tau), rel=1e-12)
