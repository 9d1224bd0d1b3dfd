"""Model-reference adaptive control, eqs 15-17 and 30-31, with Section V's choices (eq 36).

The controller of the paper, written once in CasADi symbols:

.. math::

    \\dot w_1 = F w_1 + g\\,u_p, \\qquad \\dot w_2 = F w_2 + g\\,y_p, \\qquad
    w = [w_1^T, w_2^T, y_p, r]^T, \\qquad \\dot\\varphi = -p_0 \\varphi + w,

    u_p = \\theta^T w - \\varphi^T \\Gamma \\varphi\\, e_1\\, \\mathrm{sgn}(\\rho^*), \\qquad
    \\dot\\theta = -\\Gamma e_1 \\varphi\\, \\mathrm{sgn}(\\rho^*), \\qquad e_1 = y_p - y_m,

with :math:`(F, g)` a realization of :math:`\\alpha(s)/\\Lambda(s)`,
:math:`\\alpha(s) = [s^{n-2}, \\dots, 1]^T`, and the reference model
:math:`y_m = W_m(s) r = k_m Z_m(s)/R_m(s)\\, r`.

:math:`\\rho^* = k_p / k_m`; the sign :math:`\\mathrm{sgn}(\\rho^*) = \\mathrm{sgn}(k_p)
\\,\\mathrm{sgn}(k_m)` is taken from the simulated plant's high-frequency gain and the
reference model's leading numerator coefficient. Eq 36 prints the law without the sign
(:math:`\\dot\\theta = -\\Gamma e_1 \\varphi`), which is the same law when :math:`k_p > 0`
(``k_m = 1`` here); for a plant with :math:`k_p < 0` eq 36 as printed adapts in the wrong
direction: in the Lyapunov derivative (eq 27) the sign-indefinite cross term
:math:`\\rho^* e_1 \\tilde\\theta^T\\varphi` is doubled instead of cancelled. On a
:math:`k_p < 0` test plant tracking a two-sine reference (``tests/control/test_loop.py``)
the RMS tracking error over the last 5 of 30 s is 7.6 times that of the first 5 s with eq 36
as printed, 1.6 times with eqs 30-31.

Public functions
----------------
``filter_realization(lambda_den) -> (F, g)``;
``reference_realization(num, den) -> (A_m, B_m, C_m, labels)``;
``sign_rho(plant, mrac) -> int``;
``mrac_law(theta, w, phi, e1, gamma, sign) -> (u_p, theta_dot)`` (CasADi expressions).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from workbench.errors import ParameterError
from workbench.plant.model import Plant
from workbench.study.model import Mrac


def filter_realization(lambda_den: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Controllable realization :math:`(F, g)` of :math:`\\alpha(s)/\\Lambda(s)`.

    Parameters
    ----------
    lambda_den
        Monic :math:`\\Lambda(s)`, highest power first, degree :math:`n - 1 \\ge 1`.

    Returns
    -------
    F, g
        ``F`` is ``(n-1, n-1)``, ``g`` is ``(n-1,)``, with
        :math:`(sI - F)^{-1} g = [s^{n-2}, \\dots, s, 1]^T / \\Lambda(s)`.
        For :math:`\\Lambda = s + 2`: ``F = [[-2]]``, ``g = [1]`` (eq 36).
    """
    coeffs = np.asarray(lambda_den, float)
    m = len(coeffs) - 1
    if m < 1 or coeffs[0] != 1.0:
        raise ParameterError(
            f"mrac.lambda_den must be monic of degree >= 1, got {list(lambda_den)}"
        )
    F = np.zeros((m, m))
    F[0, :] = -coeffs[1:]
    F[1:, :-1] += np.eye(m - 1)
    g = np.zeros(m)
    g[0] = 1.0
    return F, g


def reference_realization(
    num: tuple[float, ...], den: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """State-space realization of :math:`W_m(s)` = num/den (den monic, strictly proper).

    For a constant numerator :math:`k_m` the states are the output and its derivatives,
    labelled ``ym``, ``ym_dot``, ``ym_ddot``, ...; otherwise a controllable canonical form
    with labels ``xm_1``, ...

    Returns
    -------
    A_m, B_m, C_m, labels
        ``A_m`` ``(q, q)``, ``B_m`` ``(q,)``, ``C_m`` ``(q,)``, ``q = len(den) - 1``.
    """
    n = np.asarray(num, float)
    d = np.asarray(den, float)
    q = len(d) - 1
    if q < 1 or d[0] != 1.0 or len(n) > q:
        raise ParameterError(
            "mrac.reference_num/reference_den must be strictly proper with a monic "
            f"denominator, got {list(num)} / {list(den)}"
        )
    A = np.zeros((q, q))
    A[:-1, 1:] = np.eye(q - 1)
    A[-1, :] = -d[1:][::-1]
    B = np.zeros(q)
    C = np.zeros(q)
    if len(n) == 1:
        B[-1] = n[0]
        C[0] = 1.0
        names = ["ym", "ym_dot", "ym_ddot"]
        labels = tuple(names[i] if i < 3 else f"ym_d{i}" for i in range(q))
    else:
        B[-1] = 1.0
        C[: len(n)] = n[::-1]
        labels = tuple(f"xm_{i + 1}" for i in range(q))
    return A, B, C, labels


def sign_rho(plant: Plant, mrac: Mrac) -> int:
    """:math:`\\mathrm{sgn}(\\rho^*) = \\mathrm{sgn}(k_p / k_m)` from the plant and W_m."""
    k_m = float(mrac.reference_num[0])
    return int(plant.sign_kp * (1 if k_m > 0 else -1))


def mrac_law(
    theta: ca.SX, w: ca.SX, phi: ca.SX, e1: ca.SX, gamma: np.ndarray, sign: int
) -> tuple[ca.SX, ca.SX]:
    """The control and adaptive laws, eqs 30-31.

    .. math::

        u_p = \\theta^T w - \\varphi^T \\Gamma \\varphi\\, e_1 \\mathrm{sgn}(\\rho^*), \\qquad
        \\dot\\theta = -\\Gamma e_1 \\varphi\\, \\mathrm{sgn}(\\rho^*)

    Parameters
    ----------
    theta, w, phi
        Column vectors of length 2n.
    e1
        Scalar tracking error :math:`y_p - y_m`.
    gamma
        Diagonal of :math:`\\Gamma` (positive).
    sign
        :math:`\\mathrm{sgn}(\\rho^*)`, +1 or -1.

    Returns
    -------
    u_p, theta_dot
    """
    G = ca.DM(np.asarray(gamma, float))
    gphi = G * phi
    u_p = ca.dot(theta, w) - ca.dot(phi, gphi) * e1 * sign
    theta_dot = -gphi * e1 * sign
    return u_p, theta_dot
