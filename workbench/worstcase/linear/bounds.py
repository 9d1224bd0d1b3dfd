r"""Analytic worst-case bounds for linear closed loops, from the loop's own CasADi right-hand side.

For a linear loop :math:`\dot x = A x + B d,\ y = C x` started at rest, the output is the
convolution :math:`y(t) = \int_0^t h(t - s)\, d(s)\, ds` with :math:`h(\tau) = C e^{A\tau} B`.
Under :math:`|d| \le \bar d`:

.. math::

    \sup_{|d| \le \bar d} |y(T)| = \bar d \int_0^T |h(\tau)|\, d\tau = \bar d\, \|h\|_{1,[0,T]},

reached by :math:`d(t) = \bar d\, \mathrm{sign}\, h(T - t)`. The truncated l1 norm grows with
:math:`T`, so it also bounds the peak of :math:`|y|` over any window ending at :math:`T`. With
:math:`d` piecewise constant on a grid of step :math:`\Delta` the reachable value is
:math:`\bar d \sum_j |g_j|`, :math:`g_j = C e^{A(T - t_{j+1})} \Psi(\Delta) B`,
:math:`\Psi(\tau) = \int_0^\tau e^{As} ds` (:func:`l1_grid`); it tends to the continuous value
(:func:`l1_continuous`) as :math:`\Delta \to 0`.

For the output energy, causality and Parseval give
:math:`\int_0^T y^2 \le \|G\|_\infty^2 \int_0^T d^2 \le \|G\|_\infty^2 \bar d^2 T`
(:func:`hinf_norm`, Boyd-Balakrishnan-Bruinsma iteration on the Hamiltonian matrix).

Everything is computed with matrix exponentials of the exact (Jacobian) state-space data of the
loop, never with the simulator whose results these bounds check.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg as sla

from workbench.worstcase.validated.float_side import l1_float


@dataclass(frozen=True, eq=False)
class LinearLoop:
    """State-space data ``(A, B, C, D)`` from the disturbance ``d`` to the output ``y``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float

    @property
    def stable(self) -> bool:
        """True when every eigenvalue of ``A`` has a negative real part."""
        return bool(np.all(np.linalg.eigvals(self.A).real < 0)) if self.A.size else True


def linearise(loop: Any, *, rtol: float = 1e-8) -> LinearLoop | None:
    """Exact linear model of ``loop.rhs`` about its rest state ``x0`` (control on, ``r = 0``).

    States whose derivative vanishes identically (theta of the non-adaptive controllers) stay at
    their ``x0`` values and are removed; on the remaining states the rhs must be affine in
    ``(x, d)``, which is checked at random points.

    Parameters
    ----------
    loop : ClosedLoop
        Anything with ``rhs`` (inputs ``x, d, r, on``; outputs ``xdot, y``) and ``x0``.
    rtol : float
        Relative mismatch allowed between the rhs and its linearisation at the test points.

    Returns
    -------
    LinearLoop or None
        ``None`` when the loop is not linear (adaptive, sliding-mode) or ``x0`` is not at rest.
    """
    rhs = loop.rhs
    n = int(rhs.size1_in(0))
    x0 = np.asarray(loop.x0, float).ravel()
    x = ca.MX.sym("x", n)
    d = ca.MX.sym("d")
    out = rhs(x=x, d=d, r=0.0, on=1.0)
    xdot, y = out["xdot"], out["y"]
    f = ca.Function("lin_f", [x, d], [xdot, y])
    jac = ca.Function(
        "lin_jac",
        [x, d],
        [ca.jacobian(xdot, x), ca.jacobian(xdot, d), ca.jacobian(y, x), ca.jacobian(y, d)],
    )
    f0, y0 = (np.array(v, float).ravel() for v in f(x0, 0.0))
    if np.abs(f0).max(initial=0.0) > 1e-12 or np.abs(y0).max(initial=0.0) > 1e-12:
        return None
    rng = np.random.default_rng(0)
    probes = [(x0 + rng.normal(size=n), float(rng.normal())) for _ in range(3)]
    frozen = np.ones(n, bool)
    for xt, dt in probes:
        frozen &= np.abs(np.array(f(xt, dt)[0], float).ravel()) == 0.0
    active = np.nonzero(~frozen)[0]
    A, B, C, D = (np.array(v, float) for v in jac(x0, 0.0))
    A, B, C = A[np.ix_(active, active)], B[active], C[:, active]
    for _ in range(3):
        delta = np.zeros(n)
        delta[active] = rng.normal(size=active.size)
        dt = float(rng.normal())
        fx, yx = (np.array(v, float).ravel() for v in f(x0 + delta, dt))
        lin_f = A @ delta[active] + B.ravel() * dt
        lin_y = float((C @ delta[active]).ravel()[0]) + float(D.ravel()[0]) * dt
        fscale = 1.0 + np.abs(lin_f).max(initial=0.0)
        if np.abs(fx[active] - lin_f).max(initial=0.0) > rtol * fscale:
            return None
        if abs(float(yx[0]) - lin_y) > rtol * (1.0 + abs(lin_y)):
            return None
    return LinearLoop(A=A, B=B.reshape(-1, 1), C=C.reshape(1, -1), D=float(D.ravel()[0]))


def exp_integral(A: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A tau}, int_0^tau e^{A s} ds)`` from one exponential of a block matrix."""
    n = A.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = A
    big[:n, n:] = np.eye(n)
    e = sla.expm(big * tau)
    return e[:n, :n], e[:n, n:]


def power_rows(ad: np.ndarray, b: np.ndarray, count: int, block: int = 256) -> np.ndarray:
    """Rows ``ad^k b`` for ``k = 0 .. count - 1``, a block of powers at a time."""
    first = np.empty((block, b.size))
    v = b.copy()
    for k in range(block):
        first[k] = v
        v = ad @ v
    jump = np.linalg.matrix_power(ad, block).T
    out = np.empty((count, b.size))
    rows = first
    for start in range(0, count, block):
        stop = min(count, start + block)
        out[start:stop] = rows[: stop - start]
        rows = rows @ jump
    return out


def l1_grid(lin: LinearLoop, *, horizon: float, grid: float) -> tuple[float, np.ndarray]:
    """``sum_j |g_j|`` for ``d`` piecewise constant on the grid, and the worst signal's sign.

    Parameters
    ----------
    lin : LinearLoop
        Loop data.
    horizon, grid : float
        ``T`` and ``Delta`` in seconds; ``T / Delta`` is rounded to an integer.

    Returns
    -------
    value : float
        The largest ``|y(T)|`` reachable with ``|d| <= 1`` on the grid.
    sign : numpy.ndarray
        ``sign(g_j)`` per cell, i.e. the worst signal with ``dbar = 1``.
    """
    n_cells = int(round(horizon / grid))
    ad, psi = exp_integral(lin.A, grid)
    back = power_rows(ad, (psi @ lin.B).ravel(), n_cells) @ lin.C.ravel()  # cells counted from T
    g = back[::-1].copy()
    g[-1] += lin.D
    return float(np.abs(g).sum()), np.sign(g)


def l1_continuous(lin: LinearLoop, *, horizon: float) -> float:
    r"""``int_0^T |C e^{A t} B| dt + |D|``, integrated exactly between the zero crossings of h.

    The floating-point l1 integral of the validated argument's float side
    (:func:`workbench.worstcase.validated.float_side.l1_float`): crossings found on a grid that
    resolves the fastest mode and refined, then the primitive
    :math:`F(t) = C \Psi(t) B` differenced between them. Not validated.
    """
    return l1_float(lin.A, lin.B, lin.C, lin.D, horizon=horizon)


def _gain(lin: LinearLoop, omega: float) -> float:
    n = lin.A.shape[0]
    g = lin.C @ np.linalg.solve(1j * omega * np.eye(n) - lin.A, lin.B) + lin.D
    return float(np.abs(g.ravel()[0]))


def hinf_norm(lin: LinearLoop, *, rtol: float = 1e-9) -> tuple[float, float]:
    """H-infinity norm of ``C (sI - A)^{-1} B + D`` and the frequency (rad/s) where it peaks.

    Boyd-Balakrishnan-Bruinsma: the Hamiltonian of level ``gamma`` has imaginary eigenvalues
    exactly at the frequencies where the gain equals ``gamma``; the midpoints of those intervals
    give a better lower bound. Infinite (``inf``, ``nan``) for an unstable ``A``.
    """
    if not lin.stable:
        return float("inf"), float("nan")
    eig = np.linalg.eigvals(lin.A)
    candidates = [0.0] + [abs(float(e.imag)) for e in eig] + [float(abs(e)) for e in eig]
    gains = [_gain(lin, w) for w in candidates]
    best = int(np.argmax(gains))
    low, w_peak = gains[best], candidates[best]
    n = lin.A.shape[0]
    bb, cc = lin.B @ lin.B.T, lin.C.T @ lin.C
    for _ in range(100):
        gamma = (1 + 2 * rtol) * low
        if gamma <= abs(lin.D):
            break
        r = gamma**2 - lin.D**2
        a = lin.A + lin.B @ lin.C * (lin.D / r)
        ham = np.block([[a, bb / r], [-cc * (1 + lin.D**2 / r), -a.T]]) if n else np.zeros((0, 0))
        ev = np.linalg.eigvals(ham)
        scale = max(1.0, float(np.max(np.abs(ev))))
        imag = np.sort([float(e.imag) for e in ev if abs(e.real) < 1e-7 * scale and e.imag > 0])
        if imag.size == 0:
            break
        edges = np.concatenate([[0.0], imag]) if imag.size % 2 else imag
        mids = 0.5 * (edges[:-1] + edges[1:]) if edges.size > 1 else edges
        trial = [(_gain(lin, float(w)), float(w)) for w in mids]
        g_new, w_new = max(trial)
        if g_new <= low * (1 + rtol):
            break
        low, w_peak = g_new, w_new
    return low, w_peak


def linear_bounds(
    lin: LinearLoop, *, dbar: float, horizon: float, grid: float, energy_bound: float | None
) -> dict[str, Any]:
    """Every bound the objectives of :mod:`workbench.worstcase.problem` can be checked against.

    Returns
    -------
    dict
        ``peak`` and ``final``: ``dbar * ||h||_1`` over ``[0, T]`` (continuous time);
        ``peak_grid``: the value reachable on the grid; ``energy``: ``||G||_inf^2`` times the
        largest disturbance energy (``dbar^2 T``, or ``energy_bound`` if smaller), ``None`` if
        the loop is unstable; ``hinf`` and ``hinf_omega``; ``worst_sign``: the worst grid signal.
    """
    grid_value, sign = l1_grid(lin, horizon=horizon, grid=grid)
    cont = l1_continuous(lin, horizon=horizon)
    hinf, w = hinf_norm(lin)
    energy_in = dbar**2 * horizon
    if energy_bound is not None:
        energy_in = min(energy_in, energy_bound)
    energy = hinf**2 * energy_in if np.isfinite(hinf) else None
    return {
        "peak": dbar * cont,
        "final": dbar * cont,
        "peak_grid": dbar * grid_value,
        "energy": energy,
        "hinf": hinf if np.isfinite(hinf) else None,
        "hinf_omega": w if np.isfinite(hinf) else None,
        "worst_sign": sign,
    }
