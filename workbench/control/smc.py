"""Smooth sliding-mode compensator, eqs 32-35, and the two ways of obtaining de1/dt.

.. math::

    s = \\dot e_1 + \\lambda e_1, \\qquad u_s = -\\eta \\tanh(a s), \\qquad u = u_p + u_s.

:math:`\\dot e_1` is not measured. Two sources are offered (``smc.derivative``):

``"ideal"``
    From the closed-loop model's state derivative, as the paper's Simulink diagram can do:
    :math:`\\dot e_1 = C_p \\dot x_p - \\dot y_m = C_p A_p x_p - C_m (A_m x_m + B_m r)`.
    The term :math:`C_p B_p (u + d)` is *omitted*: the controller does not know the
    disturbance ``d`` (it is not measured physically), and for the relative-degree-2 plants of
    the paper :math:`C_p B_p = 0` exactly (modal plants have ``B`` in the velocity rows and ``C``
    in the position columns), so nothing is lost there;
    :func:`workbench.control.loop.build_closed_loop` refuses a plant with
    :math:`C_p B_p \\neq 0` for this choice.

``"filtered"``
    An implementable first-order filtered differentiator of the measured error,
    :math:`\\hat{\\dot e}_1 = \\frac{s}{\\tau s + 1} e_1`, realized with one state ``z``:
    :math:`\\dot z = (e_1 - z)/\\tau`, :math:`\\hat{\\dot e}_1 = (e_1 - z)/\\tau`.

Public functions
----------------
``sliding_surface(e1, e1_dot, lam)``, ``smc_control(s, eta, a)``,
``filtered_derivative(e1, z, tau) -> (estimate, z_dot)`` (CasADi expressions).
"""

from __future__ import annotations

import casadi as ca


def sliding_surface(e1: ca.SX, e1_dot: ca.SX, lam: float) -> ca.SX:
    """Eq 32: :math:`s = \\dot e_1 + \\lambda e_1`."""
    return e1_dot + lam * e1


def smc_control(s: ca.SX, eta: float, a: float) -> ca.SX:
    """Eq 35's compensator: :math:`u_s = -\\eta \\tanh(a s)`."""
    return -eta * ca.tanh(a * s)


def filtered_derivative(e1: ca.SX, z: ca.SX, tau: float) -> tuple[ca.SX, ca.SX]:
    """First-order filtered differentiator :math:`s/(\\tau s + 1)` with state ``z``.

    Returns
    -------
    estimate, z_dot
        :math:`(e_1 - z)/\\tau` for both: the estimate of :math:`\\dot e_1` and :math:`\\dot z`.
    """
    rate = (e1 - z) / tau
    return rate, rate
