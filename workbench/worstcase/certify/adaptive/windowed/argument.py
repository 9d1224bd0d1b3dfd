r"""A windowed (time-resolved) certificate of the adaptive loops: ``method = "windowed_excursion"``.

The argument
------------
Cut :math:`[0, T]` into :math:`W` equal windows :math:`I_k = [t_k, t_{k+1}]`, :math:`h = T/W`.
The loop is the exact linear :math:`\zeta`-system of
:mod:`workbench.worstcase.certify.adaptive.model` (frozen at :math:`\theta(0)`, from rest), driven
by :math:`d`, :math:`\psi = \tilde\theta^T\varphi` and the compensator's remainder :math:`r`.
Instead of one bound per signal for the whole horizon (the excursion fixed point of
:mod:`workbench.worstcase.certify.adaptive.search`), claim one per window and signal:

.. math::

    |\tilde\theta_i| \le \delta_{k,i}, \quad |s| \le S_k, \quad |\psi| \le \Psi_k
    \quad\text{on } [0, t_{k+1}],

non-decreasing in :math:`k`. While they hold, the inputs on :math:`[0, t]`, :math:`t \in I_k`,
are bounded by the *piecewise-constant* envelope :math:`U_j = (\bar d, \Psi_j, \rho(S_j))` on
:math:`I_j`, :math:`j \le k`, and each output obeys

.. math::

    |o(t)| \le \sum_{m=0}^{k} c^{o,q}_m U_{q,k-m} \quad\text{summed over the inputs } q, \qquad
    c^{o,q}_m = \int_{mh}^{(m+1)h} |h_{o,q}| \;(+|D_{o,q}| \text{ for } m = 0),

because :math:`o(t) = \int_0^t h(\sigma) q(t-\sigma)d\sigma` and :math:`t - \sigma` lies in a
window of index :math:`\le k - m` when :math:`\sigma \in [mh, (m+1)h]`, where the envelope is at
most :math:`U_{k-m}` (it is non-decreasing). Likewise the Lyapunov weight gives
:math:`\|\zeta(t)\|_{P_L} \le X_k = \sum_q \|B_q\|_{P_L}\sum_m e_m U_{q,k-m}`,
:math:`e_m = \int_{mh}^{(m+1)h} e^{-\alpha\sigma}d\sigma`, and the dissipation certificates of
:mod:`workbench.worstcase.certify.adaptive.dissipation` (storage pieces = windows) give, for
:math:`t \in I_k`,

.. math::

    \pm\int_0^t y\varphi_i \le \sum_{j<k} h\,\lambda_j^T U_j^2 + (t - t_k)\lambda_k^T U_k^2
    + \nu(t) X_k^2,

affine in :math:`t` on the window, so at most its larger end value. This yields the derived
bounds :math:`\delta'_k, S'_k, \Psi'_k` (and :math:`|y| \le Y_k`). Each derived bound for window
:math:`k` uses the claimed bounds of windows :math:`\le k` only. *First-exit bootstrap*: if every
derived bound is strictly below its claim, no claim can be reached first. Suppose one were, first
at :math:`t^*` in window :math:`k`; up to :math:`t^*` all claims held (continuity: every signal is
continuous and starts at 0), so the derived bounds hold on :math:`[0, t^*]`, and they are strictly
smaller, so by continuity the signal is strictly below its claim at :math:`t^*`, a contradiction.
Hence the claims hold on all of :math:`[0, T]` (the solution exists there since it stays
bounded), and :math:`\sup_{t \le T}|y| \le \max_k Y_k`.

The gain over the single fixed point: early windows see the small excursion they actually
allow, not the whole horizon's, and the finite-horizon norms :math:`\sum_{m \le k} c_m` of early
windows are smaller. The loop is *not* re-frozen at a moving centre of theta: every window keeps
the coordinates frozen at :math:`\theta(0)` (and so the dissipation storages of one
:math:`\zeta`-system), which is what lets the state bound pass from window to window without an
initial-state set. (Re-freezing per segment was measured: the change of centre is exact, but
the next segment's initial state, carried as a ball of the Lyapunov weight, adds an
initial-state term of 0.20 to ``y`` after 5 s at dbar 1 against a segment peak bound of 0.11,
and the next segment's fixed point diverges; see docs/certificates.rst.)

*Frozen at a centre.* Any fixed :math:`\theta_c` may replace :math:`\theta(0)` as the point
the loop is frozen at (:func:`~workbench.worstcase.certify.adaptive.model.build_model`'s
``centre``): :math:`A_0(\theta_c) = A_0(\theta(0)) + B_v(\theta_c - \theta(0))^T C_w` exactly
(:func:`~workbench.worstcase.certify.adaptive.fidelity.centre_matches`), and with
:math:`\tilde\theta = \theta - \theta_c` the loop is the same linear system. Only
:math:`\tilde\theta(0) = o = \theta(0) - \theta_c` is no longer 0; :math:`\psi` and
:math:`\zeta` still start at 0 since :math:`\varphi(0) = 0`. The storages bound each sign,
:math:`\sigma\int_0^t y\varphi_i \le B^\sigma`, so
:math:`|\theta_i - \theta_{c,i}| \le \max(o_i + \Gamma_i B^{-\mathrm{sgn}\rho^*},
\Gamma_i B^{\mathrm{sgn}\rho^*} - o_i)`, which is :math:`\ge |o_i|`: the claims start strictly
inside and the bootstrap is unchanged. theta drifts one way (the adaptation integral of
:math:`y\varphi_1` has a sign on the paper study), so freezing at the centre of the proven
range of :math:`\theta(T)` halves the excursion the frozen loop carries
(:func:`~workbench.worstcase.certify.adaptive.windowed.search._recentred`).

Soundness: the float search proposes the multipliers and the claim;
:func:`~workbench.worstcase.certify.adaptive.windowed.recheck.recheck_windowed` rebuilds the exact
model, decides every matrix inequality in exact rational arithmetic
(:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate`,
:func:`~workbench.worstcase.certify.adaptive.dissipation.check_lyapunov`), bounds each chunk
:math:`c_m` from above by :func:`~workbench.worstcase.validated.chunks.l1_chunks` (one validated
partition of :math:`[0, T]` per channel, cut again at the window ends rounded outward; every
part's contribution proven as in :func:`~workbench.worstcase.validated.l1.l1_upper`), adds the
proven rounding terms of
:func:`~workbench.worstcase.certify.adaptive.recheck.rounding_terms`, and evaluates the map in arb
balls at the claim, which must be a strict post-fixed point.

The module holds the argument and its map, shared by the float search
(:mod:`~workbench.worstcase.certify.adaptive.windowed.search`, with the public entry
:func:`~workbench.worstcase.certify.adaptive.windowed.search.windowed_bound`) and the
validated re-check (:mod:`~workbench.worstcase.certify.adaptive.windowed.recheck`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from flint import arb

from workbench.worstcase.certify.adaptive.excursion import Rates, rho_of
from workbench.worstcase.certify.adaptive.model import (
    AdaptiveModel,
)
from workbench.worstcase.certify.certificate import (
    Failed,
)

if TYPE_CHECKING:
    from workbench.worstcase.certify.adaptive.windowed.constraint import PsiConstraint

__all__ = [
    "ASSUMPTIONS",
    "METHOD",
    "WindowFailed",
    "Windowed",
    "envelope_sum",
    "inside",
    "windowed_map",
]

METHOD = "windowed_excursion"

ASSUMPTIONS = (
    "d measurable with |d(t)| <= dbar on [0, T]; r = 0; the loop starts at rest with "
    "theta(0) = mrac.theta0",
    "the loop equals the exact rational model rebuilt from its setup (proven: its CasADi "
    "graph replayed as an exact polynomial, the tanh compensator matched node for node)",
    "[0, T] cut into equal windows; per window a claimed bound on theta - theta_c (theta_c = "
    "theta(0), or the certificate's centre: the frozen loop shifted exactly), s and psi, "
    "non-decreasing; derived bounds from l1 chunks of the transformed linear loop over the "
    "piecewise-constant input envelope; a strict post-fixed point closes the first-exit "
    "bootstrap window by window",
    "the adaptation integrals bounded by dissipation inequalities with a storage piecewise "
    "affine in t (one piece per window), checked in exact rational arithmetic",
    "l1 chunks bounded from one validated ball-arithmetic partition (python-flint arb), plus a "
    "proven bound for the rounding of the model to floats",
    "with bound_details.psi_constrained: the storage inequalities also carry an S-procedure "
    "term for psi^2 <= sum_i kappa_i phi_i^2 (Cauchy-Schwarz, from an assumed excursion and a "
    "split checked exactly to lie in the simplex); the map gives no bound for a claim outside "
    "the assumed excursion",
)


@dataclass(frozen=True)
class WindowFailed(Failed):
    """A :class:`Failed` of the windowed fixed point, with the first window that diverged."""

    window: int = -1


@dataclass(eq=False)
class Windowed:
    """The data the map needs: model, chunk norms, Lyapunov weight, multipliers."""

    model: AdaptiveModel
    windows: int
    horizon: Any
    chunks: dict[str, list[list[Any]]]  # output -> input -> chunk m
    bnorm: list[Any]  # ||B_q||_{P_L} per input
    decay: list[Any]  # e_m
    rates: dict[tuple[str, int], Rates]
    corr: dict[str, list[Any]] | None = None  # rounding terms per output and input
    #: theta(0) - centre per active regressor, when the loop is frozen at a centre
    offset: list[Any] | None = None
    #: the constraint on psi the multipliers assume (:mod:`~workbench.worstcase.certify.
    #: adaptive.windowed.constraint`), or None: the map gives no bound outside it
    constraint: PsiConstraint | None = None


def envelope_sum(
    chunks: list[list[Any]], U: list[list[Any]], k: int, zero: Any, corr: list[Any] | None = None
) -> Any:
    r"""One output's bound in window *k*: :math:`\sum_q \sum_{m \le k} c^q_m U_{k-m,q}` over the
    inputs *q* of *chunks* (input -> window), plus ``corr[q] U_{k,q}`` per input with *corr*
    (the rounding terms of the re-check). Floats or arb balls alike, from *zero*."""
    tot = zero
    for q, ch in enumerate(chunks):
        for j in range(k + 1):
            tot = tot + ch[j] * U[k - j][q]
        if corr is not None:
            tot = tot + corr[q] * U[k][q]
    return tot


def _max(a: Any, b: Any) -> Any:
    return a.max(b) if isinstance(a, arb) else max(a, b)


def inside(assumed: Any, rows: Any, na: int, ball: bool = False) -> bool:
    """Whether every claimed excursion of *rows* (the first *na* entries of each) is at most the
    *assumed* one (exactly, on balls: the claims and the assumed bounds are floats, each the
    rational it represents)."""
    for k, row in enumerate(rows):
        for j in range(na):
            bound = float(assumed[k][j])
            if ball:
                if not row[j] <= arb(bound):
                    return False
            elif not float(row[j]) <= bound:
                return False
    return True


def windowed_map(
    w: Windowed, x: list[list[Any]], dbar: Any, *, ball: bool
) -> tuple[list[list[Any]], dict[str, Any]]:
    """One application of the windowed map; ``x[k] = (delta_active..., S, Psi)`` per window.

    The claimed rows are first made non-decreasing (a running maximum, which keeps the map
    monotone); the image is returned non-decreasing too, with ``info["Y"]`` the peak bound per
    window (from the image's inputs) and ``info["delta"]`` the last window's excursion bounds.
    """
    m = w.model
    na = len(m.active)
    W = w.windows
    zero: Any = arb(0) if ball else 0.0
    h = w.horizon / W
    rows: list[list[Any]] = []
    run: list[Any] | None = None
    for k in range(W):
        row = list(x[k])
        run = row if run is None else [_max(a, b) for a, b in zip(run, row, strict=True)]
        rows.append(run)

    def inputs(rs: list[list[Any]]) -> list[list[Any]]:
        out = []
        for r in rs:
            S, Psi = r[na], r[na + 1]
            out.append([dbar, Psi, rho_of(m, S, ball=ball)])
        return out

    def output(name: str, U: list[list[Any]], k: int) -> Any:
        return envelope_sum(w.chunks[name], U, k, zero, None if w.corr is None else w.corr[name])

    if w.constraint is not None and not inside(w.constraint.assumed, rows, na, ball):
        # the multipliers hold only while the excursion stays inside the assumed one
        inf: Any = arb("inf") if ball else math.inf
        return [[inf] * (na + 2) for _ in range(W)], {
            "Y": [inf] * W, "delta": [inf] * na, "range": [(-inf, inf)] * na,
        }  # fmt: skip
    U = inputs(rows)
    names = m.phi_names()
    new: list[list[Any]] = []
    cum: dict[tuple[str, int], Any] = {key: zero for key in w.rates}
    prev: list[Any] | None = None
    excursion: list[Any] = []
    for k in range(W):
        Phi = [output(nm, U, k) for nm in names]
        Psi_new = sum((rows[k][j] * Phi[j] for j in range(na)), zero)
        S_new = output("s", U, k) if m.smc else zero
        X = zero
        for q in range(m.m):
            for j in range(k + 1):
                X = X + w.bnorm[q] * w.decay[j] * U[k - j][q]
        X2 = X * X
        d_new, e_new, lo_hi = [], [], []
        for j, nm in enumerate(names):
            worst = zero
            ends: dict[int, Any] = {}
            for sign in (1, -1):
                r = w.rates[(nm, sign)]
                lam = r.lam[k]
                rate = sum(
                    (
                        (arb(float(lam[q])) if ball else float(lam[q])) * U[k][q] ** 2
                        for q in range(m.m)
                    ),
                    zero,
                )
                nu0 = arb(float(r.nu[k])) if ball else float(r.nu[k])
                nu1 = arb(float(r.nu[k + 1])) if ball else float(r.nu[k + 1])
                start = cum[(nm, sign)]
                end = start + h * rate
                cum[(nm, sign)] = end
                ends[sign] = _max(start + nu0 * X2, end + nu1 * X2)
                worst = _max(worst, ends[sign])
            gam = arb(float(m.gamma[j])) if ball else float(m.gamma[j])
            e_new.append(gam * worst)
            lo_hi.append((-gam * ends[m.sign], gam * ends[-m.sign]))
            if w.offset is None:
                d_new.append(gam * worst)
            else:  # theta_i - theta_i(0) in [-gam B^{sgn}, gam B^{-sgn}], shifted by the offset
                off = w.offset[j]
                d_new.append(_max(off + gam * ends[-m.sign], gam * ends[m.sign] - off))
        row = [*d_new, S_new, Psi_new]
        if prev is not None:
            row = [_max(a, b) for a, b in zip(prev, row, strict=True)]
            e_new = [_max(a, b) for a, b in zip(excursion, e_new, strict=True)]
        excursion = e_new
        new.append(row)
        prev = row
    U_new = inputs(new)
    Y = [output("y", U_new, k) for k in range(W)]
    # delta: the proven |theta - theta(0)| (with a centre, not the claim's |theta - centre|)
    # range: the last window's one-sided bounds on theta - theta(0) (for choosing a centre)
    return new, {"Y": Y, "delta": excursion, "range": lo_hi}


def proven_centre(m: Any, info: dict[str, Any]) -> np.ndarray:
    """The centre of the range of :math:`\theta(T)` that a claim on model *m* proves (*info*
    of :func:`windowed_map` at the claim): theta(0) plus the midpoint of its ``range``."""
    centre = np.asarray(m.theta0, float).copy()
    for j, i in enumerate(m.active):
        lo, hi = info["range"][j]
        centre[i] = m.theta0[i] + 0.5 * (float(lo) + float(hi))
    return centre
