r"""The excursion map of the adaptive-loop bound, in floats (search) and in arb balls (re-check).

State ``x = (delta_i for the active regressors, S, Psi)``; one application gives the derived
bounds of :mod:`workbench.worstcase.certify.adaptive.search` (the argument is written there).

With a plant perturbation (:class:`~workbench.worstcase.certify.adaptive.model.PlantPerturbation`,
the loop's plant replaced by any plant of a box around it) the state gains ``Q``, a bound on the
continuous signal :math:`q = \sum_j g_j|x_{p,j}| + g_b|u|` (zero at rest), and the fourth input
:math:`w = \Delta a^T x_p + \Delta b(u + d)` is bounded by :math:`W = Q + g_b\bar d`. The plant
input is :math:`u = u_0 + v + u_s` with :math:`u_0` linear in the state,
:math:`v = \tilde\theta^T w_{reg} - \mathrm{sgn}(\rho^*)\varphi^T\Gamma\varphi\,y` and
:math:`u_s = -k s + r` split as in the loop transformation (the linear part in :math:`u_0`,
:math:`|r| \le \rho`), so :math:`|u| \le U_0 + \sum_j\delta_j W_j + \sum_j\Gamma_j\Phi_j^2 Y
+ \rho` and :math:`Q' = \sum_j g_j X_j + g_b|u|_{\max}`. The map stays monotone, and the same
bootstrap closes it (``q`` is continuous and starts at 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, fmpq

from workbench.worstcase.certify.adaptive.dissipation import node_values
from workbench.worstcase.certify.adaptive.model import AdaptiveModel
from workbench.worstcase.certify.certificate import DIVERGES, HOPELESS, NOT_CONVERGED, Failed
from workbench.worstcase.certify.iteration import least_fixed_point
from workbench.worstcase.certify.sector import rho_ball, rho_float

MAX_ITER = 400
HOPELESS_REASON = "already with psi = 0 the dissipation bound puts theta past 10 |theta(0)|"


@dataclass(frozen=True, eq=False)
class Rates:
    """Dissipation multipliers for one regressor and one sign of :math:`\\int y\\varphi_i`."""

    P: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    #: the multipliers of a constraint on psi, one per piece (the windowed certificate's), or None
    mu: np.ndarray | None = None


@dataclass(eq=False)
class Search:
    """The float search's result for one ``c``: model, weights, multipliers, claimed point."""

    model: AdaptiveModel
    table: dict[str, np.ndarray]
    PL: np.ndarray
    alpha: float
    xcoef: np.ndarray
    rates: dict[tuple[str, int], Rates]
    claimed: np.ndarray | None = None
    values: dict[str, Any] = field(default_factory=dict)
    reason: str | None = None
    hopeless: bool = False


# ------------------------------------------------------------------ the map, in floats and balls


def rho_of(model: AdaptiveModel, S: Any, *, ball: bool) -> Any:
    """:math:`\\rho(S)` of the model's compensator (:mod:`workbench.worstcase.certify.sector`):
    an arb ball from the exact ``c, eta, a`` with *ball*, else a float; 0 without SMC."""
    if not model.smc:
        return arb(0) if ball else 0.0
    if ball:
        return rho_ball(S, model.c, model.eta, model.a)
    return rho_float(S, float(model.c), float(model.eta), float(model.a))


def qball(x: Fraction) -> arb:
    """An exact rational as an arb ball (at the working precision)."""
    return arb(fmpq(x.numerator, x.denominator))


def _max(a: Any, b: Any) -> Any:
    """Maximum of two floats or two arb balls (a ball containing both maxima)."""
    return a.max(b) if isinstance(a, arb) else max(a, b)


def state_size(model: AdaptiveModel) -> int:
    """Length of the map's state: the active deltas, S, Psi, and Q with a perturbation."""
    return len(model.active) + 2 + (model.perturbation is not None)


def weights(model: AdaptiveModel, x: Any, dbar: Any, *, ball: bool) -> list[Any]:
    """The input bounds ``U = (dbar, Psi, rho(S)[, Q + g_b dbar])`` at the map's state *x*."""
    na = len(model.active)
    S, Psi = x[na], x[na + 1]
    rho = rho_of(model, S if ball else float(S), ball=ball)
    U = [dbar, Psi, rho]
    pert = model.perturbation
    if pert is not None:
        gb = qball(pert.input_gain) if ball else float(pert.input_gain)
        U.append(x[na + 2] + gb * dbar)
    return U


def excursion_step(
    s: Search, x: Any, dbar: Any, horizon: Any, *, ball: bool
) -> tuple[Any, dict[str, Any]]:
    """One application of the excursion map; ``x = (delta_active..., S, Psi[, Q])``."""
    m = s.model
    na = len(m.active)
    delta = x[:na]
    U = weights(m, x, dbar, ball=ball)
    zero: Any = arb(0) if ball else 0.0

    def lin(row: Any) -> Any:
        return lin_at(row, U, zero)

    names = m.phi_names()
    Phi = [lin(s.table[nm]) for nm in names]
    Psi_new = sum((delta[j] * Phi[j] for j in range(na)), arb(0) if ball else 0.0)
    S_new: Any = lin(s.table["s"]) if m.smc else (arb(0) if ball else 0.0)
    X = lin(s.xcoef)
    d_new = []
    for j, nm in enumerate(names):
        worst = arb(0) if ball else 0.0
        for sign in (1, -1):
            r = s.rates[(nm, sign)]
            lam: Any = [[arb(float(v)) for v in row] for row in r.lam] if ball else r.lam
            nu: Any = [arb(float(v)) for v in r.nu] if ball else r.nu
            U2 = [u**2 for u in U]
            for val in node_values(lam, nu, U2, X**2, horizon):
                worst = _max(worst, val)
        gam = arb(float(m.gamma[j])) if ball else m.gamma[j]
        d_new.append(gam * worst)
    new = [*d_new, S_new, Psi_new]
    info: dict[str, Any] = {}
    if m.perturbation is not None:
        new.append(perturbation_bound(s, U, delta, Phi, ball=ball))
        info["Q"] = new[-1]
    U_new = weights(m, new, dbar, ball=ball)
    Y = lin_at(s.table["y"], U_new, zero)
    info.update(Y=Y, Phi=Phi, rho=U_new[2], delta=d_new, S=S_new, Psi=Psi_new)
    return new, info


def lin_at(row: Any, U: list[Any], zero: Any) -> Any:
    """``sum_k row[k] U[k]``."""
    return sum((row[k] * U[k] for k in range(len(U))), zero)


def perturbation_bound(s: Search, U: list[Any], delta: Any, Phi: list[Any], *, ball: bool) -> Any:
    """``Q' = sum_j g_j X_j + g_b |u|max`` at the input bounds *U* (module docstring)."""
    m = s.model
    pert = m.perturbation
    assert pert is not None
    zero: Any = arb(0) if ball else 0.0

    def num(v: Fraction | float) -> Any:
        return qball(Fraction(v)) if ball else float(v)

    Y = lin_at(s.table["y"], U, zero)
    u_max = lin_at(s.table["u0"], U, zero)
    for j, i in enumerate(m.active):
        gam = arb(float(m.gamma[j])) if ball else m.gamma[j]
        u_max = u_max + delta[j] * lin_at(s.table[f"w_{i + 1}"], U, zero) + gam * Phi[j] ** 2 * Y
    if m.smc:  # u_s = -k s + r: the linear part is in u0, the remainder |r| <= rho = U[2]
        u_max = u_max + U[2]
    Q = num(pert.input_gain) * u_max
    for j, g in enumerate(pert.state_gains):
        Q = Q + num(g) * lin_at(s.table[f"xp_{j + 1}"], U, zero)
    return Q


def fixed_point(s: Search, dbar: float, horizon: float) -> tuple[np.ndarray, dict] | Failed:
    """Least fixed point from zero, or why it does not close.

    Status :data:`~workbench.worstcase.certify.certificate.HOPELESS` when the map leaves the
    bounded region at its first step (already with ``psi = 0``), else ``DIVERGES`` or
    ``NOT_CONVERGED``.
    """
    na = len(s.model.active)
    scale = 1.0 + float(np.max(np.abs(s.model.theta0)))

    def step(x: np.ndarray) -> tuple[np.ndarray, dict]:
        new, info = excursion_step(s, x, dbar, horizon, ball=False)
        return np.asarray(new, float), info

    got = least_fixed_point(
        step,
        np.zeros(state_size(s.model)),
        limit=MAX_ITER,
        escaped=lambda new: bool(
            not np.all(np.isfinite(new))
            or np.any(new[:na] > 10 * scale)
            or np.any(new[na + 1 :] > 1e6)
        ),
        converged=lambda new, x: bool(np.all(np.abs(new - x) <= 1e-13 * (np.abs(new) + 1e-300))),
    )
    if got.point is not None:
        return got.point, got.info
    if got.escaped:
        first = got.steps == 1
        return Failed(
            HOPELESS if first else DIVERGES,
            f"excursion fixed point diverges: delta = {np.array2string(got.last[:na], precision=3)}"
            f" after {got.steps} iterations (theta(0) has size {scale - 1:.3g})"
            + (f"; {HOPELESS_REASON}" if first else ""),
        )
    return Failed(
        NOT_CONVERGED,
        f"excursion fixed point not reached in {MAX_ITER} iterations: delta = {got.last[:na]}",
    )
