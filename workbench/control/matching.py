r"""Model matching (paper eqs 14-21) and the MRAC error model (eqs 18-24).

With the controller of eq 14, :math:`u_p = \theta_1^T \frac{\alpha}{\Lambda} u_p
+ \theta_2^T \frac{\alpha}{\Lambda} y_p + \theta_3 y_p + \theta_4 r`, and the plant
:math:`y_p = k_p Z_p/R_p\, u_p`, the closed loop from ``r`` to ``y_p`` is

.. math::

    \frac{y_p}{r} = \frac{\theta_4 k_p Z_p \Lambda}
        {(\Lambda - \theta_1^T\alpha) R_p - k_p Z_p (\theta_2^T\alpha + \theta_3 \Lambda)} .

It equals :math:`W_m = k_m Z_m / R_m` when :math:`\theta_4^* = k_m/k_p` and the matching
identity (with :math:`\Lambda = \Lambda_0 Z_m`)

.. math::

    \theta_1^{*T}\alpha R_p + k_p Z_p (\theta_2^{*T}\alpha + \theta_3^* \Lambda)
        = \Lambda R_p - Z_p \Lambda_0 R_m

holds. Both sides have degree :math:`2n - 2` (the monic :math:`s^{2n-1}` cancels), so equating
coefficients gives :math:`2n - 1` linear equations in the :math:`2n - 1` unknowns
:math:`(\theta_1^*, \theta_2^*, \theta_3^*)`, uniquely solvable when :math:`R_p, Z_p` are coprime.
For :math:`n = 2`, :math:`\Lambda = s + \lambda`, :math:`R_p = s^2 + a_1 s + a_0`,
:math:`R_m = s^2 + b_1 s + b_0`, :math:`Z_m = Z_p = 1`:

.. math::

    \theta_1^* = a_1 - b_1, \quad
    k_p\theta_3^* = \lambda(a_1 - b_1) + a_0 - b_0 - \theta_1^* a_1, \quad
    k_p\theta_2^* = \lambda(a_0 - b_0) - \theta_1^* a_0 - \lambda k_p \theta_3^* .

State space (eq 21, derived): with :math:`Y_c = [x_p; w_1; w_2]`,
:math:`\dot Y_c = A_c Y_c + B_c \theta_4^* r + B_c (u_p - \theta^{*T} w)` where

.. math::

    A_c = \begin{bmatrix} A_p + B_p\theta_3^* C_p^T & B_p\theta_1^{*T} & B_p\theta_2^{*T} \\
        g\theta_3^* C_p^T & F + g\theta_1^{*T} & g\theta_2^{*T} \\ g C_p^T & 0 & F\end{bmatrix},
    \qquad B_c = \begin{bmatrix} B_p \\ g \\ 0 \end{bmatrix}.

The printed eq 21 has the same :math:`A_c` but :math:`B_c = [B_p; 0; 0]`: it drops the path of
:math:`u_p` into the filter :math:`w_1` (eq 15). Both are kept (``B_c`` and ``B_c_printed``); the
derived one is used downstream.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.control.mrac import filter_realization
from workbench.errors import ParameterError
from workbench.plant.model import Plant, TransferFunction
from workbench.study.model import Mrac

_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ErrorModel:
    r"""The error model of eqs 18-24 for one plant and MRAC design.

    Attributes
    ----------
    theta_star : ndarray, shape (2n,)
        Matching parameters :math:`[\theta_1^*, \theta_2^*, \theta_3^*, \theta_4^*]`.
    A_c, B_c, C_c : ndarray
        Non-minimal closed-loop realisation at :math:`\theta = \theta^*` (eq 21, derived
        ``B_c = [B_p; g; 0]``), ``C_c`` a column, :math:`C_c^T = [C_p^T, 0, 0]`.
    Bbar_c : ndarray
        :math:`\bar B_c = B_c \theta_4^*`.
    B_1 : ndarray
        :math:`B_1 = A_c \bar B_c + p_0 \bar B_c` (eq 24).
    B_c_printed, Bbar_c_printed, B_1_printed : ndarray
        The same with eq 21's printed :math:`B_c = [B_p; 0; 0]`.
    F, g : ndarray
        Realisation of :math:`\alpha(s)/\Lambda(s)` (eqs 15-16).
    rho_star, k_p, k_m, p0 : float
        :math:`\rho^* = k_p/k_m`, the high-frequency gains and the filter pole.
    """

    theta_star: np.ndarray
    A_c: np.ndarray
    B_c: np.ndarray
    Bbar_c: np.ndarray
    B_1: np.ndarray
    C_c: np.ndarray
    F: np.ndarray
    g: np.ndarray
    rho_star: float
    k_p: float
    k_m: float
    p0: float
    B_c_printed: np.ndarray
    Bbar_c_printed: np.ndarray
    B_1_printed: np.ndarray

    @property
    def n(self) -> int:
        """Plant order ``n``."""
        return int(self.F.shape[0]) + 1

    @property
    def sign_rho(self) -> int:
        """sgn(rho*), as used by the adaptive law (eq 28)."""
        return 1 if self.rho_star > 0 else -1


def _plant_parts(plant: Plant) -> tuple[TransferFunction, np.ndarray, np.ndarray, np.ndarray]:
    A_p = np.atleast_2d(np.asarray(plant.A, float))
    n = A_p.shape[0]
    B_p = np.asarray(plant.B_u, float).reshape(-1, 1)
    C_p = np.asarray(plant.C, float).reshape(-1, 1)
    if A_p.shape != (n, n) or B_p.shape[0] != n or C_p.shape[0] != n:
        raise ParameterError(
            f"plant matrices must have matching dimensions (A {n}x{n}, B {n}x1, C 1x{n}), "
            f"got A {A_p.shape}, B {np.shape(plant.B_u)}, C {np.shape(plant.C)}"
        )
    if np.any(np.asarray(plant.D, float) != 0):
        raise ParameterError(f"plant.D must be 0 (strictly proper plant), got {plant.D.tolist()}")
    return plant.transfer_function, A_p, B_p, C_p


def _check_design(tf: TransferFunction, mrac: Mrac, n: int) -> None:
    k_p = tf.high_frequency_gain if len(tf.num) else 0.0
    if not (np.isfinite(k_p) and abs(k_p) > 1e-300):
        raise ParameterError(
            "the design plant's high-frequency gain k_p must be a finite non-zero number (it "
            "follows from beam.patches.actuator and beam.patches.sensor: d31, position, size), "
            f"got {k_p}"
        )
    rel_m = len(mrac.reference_den) - len(mrac.reference_num)
    if rel_m != tf.relative_degree:
        raise ParameterError(
            "mrac.reference_num/reference_den must have the plant's relative degree "
            f"n* = {tf.relative_degree}, got {rel_m}"
        )
    if tf.relative_degree != 2:
        raise ParameterError(
            "the design plant's relative degree must be 2 (paper: n* = 2; it follows from "
            f"plant.output and the patches), got {tf.relative_degree}"
        )
    if len(mrac.lambda_den) != n:
        raise ParameterError(
            f"mrac.lambda_den must have degree n - 1 = {n - 1} (plant order n = {n}), "
            f"got degree {len(mrac.lambda_den) - 1}"
        )
    if len(mrac.reference_den) == 0 or mrac.reference_den[0] != 1.0:
        raise ParameterError(f"mrac.reference_den must be monic, got {list(mrac.reference_den)}")
    if len(mrac.reference_num) == 0 or mrac.reference_num[0] == 0:
        raise ParameterError(
            f"mrac.reference_num must have a non-zero leading coefficient, "
            f"got {list(mrac.reference_num)}"
        )


def theta_star(plant: Plant, mrac: Mrac) -> np.ndarray:
    r"""Matching parameters :math:`\theta^*` of eq 14 for ``plant`` and ``mrac``.

    Solves the matching identity of the module docstring by equating coefficients.

    Parameters
    ----------
    plant : Plant
        Strictly proper plant of order ``n`` and relative degree 2.
    mrac : Mrac
        ``lambda_den`` (:math:`\Lambda`, degree ``n - 1``, containing :math:`Z_m`),
        ``reference_num/reference_den`` (:math:`W_m`, relative degree 2).

    Returns
    -------
    ndarray, shape (2n,)
        :math:`[\theta_1^{*T}, \theta_2^{*T}, \theta_3^*, \theta_4^*]`.

    Raises
    ------
    ParameterError
        Wrong relative degree, wrong degree of :math:`\Lambda`, :math:`Z_m` not a factor of
        :math:`\Lambda`, or a singular matching system (plant zeros cancel its poles).
    """
    tf, A_p, _, _ = _plant_parts(plant)
    n = A_p.shape[0]
    _check_design(tf, mrac, n)
    k_p = tf.high_frequency_gain
    Z_p = np.asarray(tf.num, float) / k_p
    R_p = np.asarray(tf.den, float)
    lam = np.asarray(mrac.lambda_den, float)
    k_m = float(mrac.reference_num[0])
    Z_m = np.asarray(mrac.reference_num, float) / k_m
    R_m = np.asarray(mrac.reference_den, float)
    lam0, rem = np.polydiv(lam, Z_m)
    if np.max(np.abs(rem), initial=0.0) > _TOL * max(1.0, float(np.max(np.abs(lam)))):
        raise ParameterError(
            f"mrac.lambda_den must contain Z_m(s) = {list(Z_m)} as a factor (eq 14), "
            f"got {list(lam)}"
        )
    rhs = np.polysub(np.polymul(lam, R_p), np.polymul(np.polymul(Z_p, lam0), R_m))
    size = 2 * n - 1  # coefficients of s^(2n-2) ... s^0
    columns: list[np.ndarray] = []
    for i in range(n - 1):  # theta_1 entry i multiplies s^(n-2-i)
        alpha_i = np.zeros(n - 1)
        alpha_i[i] = 1.0
        columns.append(_pad(np.polymul(alpha_i, R_p), size))
    for i in range(n - 1):
        alpha_i = np.zeros(n - 1)
        alpha_i[i] = 1.0
        columns.append(_pad(k_p * np.polymul(alpha_i, Z_p), size))
    columns.append(_pad(k_p * np.polymul(lam, Z_p), size))
    M = np.column_stack(columns)
    b = _pad(rhs, size)
    if np.linalg.cond(M) > 1e12:
        raise ParameterError(
            "plant must have coprime Z_p(s) and R_p(s) for model matching (eq 14), got a "
            f"singular matching system (condition number {np.linalg.cond(M):.3g})"
        )
    sol = np.linalg.solve(M, b)
    return np.concatenate([sol, [k_m / k_p]])


def _pad(poly: np.ndarray, size: int) -> np.ndarray:
    """Coefficients of *poly* as a vector of length *size* (highest power first)."""
    poly = np.trim_zeros(np.asarray(poly, float), "f")
    if len(poly) > size:
        head = poly[: len(poly) - size]
        if np.max(np.abs(head)) > _TOL * max(1.0, float(np.max(np.abs(poly)))):
            raise ParameterError(f"matching polynomial has degree {len(poly) - 1} > {size - 1}")
        poly = poly[len(poly) - size :]
    return np.concatenate([np.zeros(size - len(poly)), poly])


def error_model(plant: Plant, mrac: Mrac, *, require_hurwitz: bool = True) -> ErrorModel:
    r"""The error model (eqs 18-24) at :math:`\theta^*`, with eq 21 derived and as printed.

    Parameters
    ----------
    plant : Plant
        The design plant (strictly proper, relative degree 2).
    mrac : Mrac
        The MRAC design (``lambda_den``, ``p0``, reference model).
    require_hurwitz : bool, default True
        Raise a ParameterError if :math:`A_c` is not Hurwitz (the proof of eqs 25-29 needs it).

    Returns
    -------
    ErrorModel

    Raises
    ------
    ParameterError
        As :func:`theta_star`; also a non-Hurwitz :math:`A_c` when ``require_hurwitz``.
    """
    theta = theta_star(plant, mrac)
    tf, A_p, B_p, C_p = _plant_parts(plant)
    n = A_p.shape[0]
    F, g_flat = filter_realization(mrac.lambda_den)
    g = g_flat.reshape(-1, 1)
    m = n - 1
    t1 = theta[:m].reshape(1, -1)
    t2 = theta[m : 2 * m].reshape(1, -1)
    t3, t4 = float(theta[2 * m]), float(theta[2 * m + 1])
    A_c = np.block(
        [
            [A_p + t3 * B_p @ C_p.T, B_p @ t1, B_p @ t2],
            [t3 * g @ C_p.T, F + g @ t1, g @ t2],
            [g @ C_p.T, np.zeros((m, m)), F],
        ]
    )
    B_c = np.vstack([B_p, g, np.zeros((m, 1))])
    B_c_printed = np.vstack([B_p, np.zeros((2 * m, 1))])
    C_c = np.vstack([C_p, np.zeros((2 * m, 1))])
    if require_hurwitz:
        eig = np.linalg.eigvals(A_c)
        if np.max(eig.real) >= 0:
            raise ParameterError(
                "A_c must be Hurwitz (roots of Lambda Z_p Lambda_0 R_m in the open left "
                f"half-plane), got an eigenvalue with real part {np.max(eig.real):.6g}"
            )
    p0 = float(mrac.p0)
    k_p = tf.high_frequency_gain
    k_m = float(mrac.reference_num[0])
    Bbar = B_c * t4
    Bbar_pr = B_c_printed * t4
    return ErrorModel(
        theta_star=theta,
        A_c=A_c,
        B_c=B_c,
        Bbar_c=Bbar,
        B_1=A_c @ Bbar + p0 * Bbar,
        C_c=C_c,
        F=F,
        g=g,
        rho_star=k_p / k_m,
        k_p=k_p,
        k_m=k_m,
        p0=p0,
        B_c_printed=B_c_printed,
        Bbar_c_printed=Bbar_pr,
        B_1_printed=A_c @ Bbar_pr + p0 * Bbar_pr,
    )
