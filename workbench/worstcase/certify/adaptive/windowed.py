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
initial-state set.

*Frozen at a centre.* Any fixed :math:`\theta_c` may replace :math:`\theta(0)` as the point
the loop is frozen at (:func:`~workbench.worstcase.certify.adaptive.model.build_model`'s
``centre``): :math:`A_0(\theta_c) = A_0(\theta(0)) + B_v(\theta_c - \theta(0))^T C_w` exactly
(:func:`~workbench.worstcase.certify.adaptive.model.centre_matches`), and with
:math:`\tilde\theta = \theta - \theta_c` the loop is the same linear system. Only
:math:`\tilde\theta(0) = o = \theta(0) - \theta_c` is no longer 0; :math:`\psi` and
:math:`\zeta` still start at 0 since :math:`\varphi(0) = 0`. The storages bound each sign,
:math:`\sigma\int_0^t y\varphi_i \le B^\sigma`, so
:math:`|\theta_i - \theta_{c,i}| \le \max(o_i + \Gamma_i B^{-\mathrm{sgn}\rho^*},
\Gamma_i B^{\mathrm{sgn}\rho^*} - o_i)`, which is :math:`\ge |o_i|`: the claims start strictly
inside and the bootstrap is unchanged. theta drifts one way (the adaptation integral of
:math:`y\varphi_1` has a sign on the paper study), so freezing at the centre of the proven
range of :math:`\theta(T)` halves the excursion the frozen loop carries (:func:`_recentred`).

Soundness: the float search proposes the multipliers and the claim; :func:`recheck_windowed`
rebuilds the exact model, decides every matrix inequality in exact rational arithmetic
(:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate`,
:func:`~workbench.worstcase.certify.adaptive.dissipation.check_lyapunov`), bounds each chunk
:math:`c_m` from above by :func:`~workbench.worstcase.validated.l1.l1_chunks` (one validated
partition of :math:`[0, T]` per channel, cut again at the window ends rounded outward; every
part's contribution proven as in :func:`~workbench.worstcase.validated.l1.l1_upper`), adds the
proven rounding terms of
:func:`~workbench.worstcase.certify.adaptive.recheck.rounding_terms`, and evaluates the map in arb
balls at the claim, which must be a strict post-fixed point.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, ctx

from workbench.worstcase.certify.adaptive.dissipation import (
    RateSolver,
    check_lyapunov,
    check_rate,
    lyapunov_weight,
)
from workbench.worstcase.certify.adaptive.excursion import Rates, qball, rho_of
from workbench.worstcase.certify.adaptive.model import (
    AdaptiveModel,
    build_model,
    centre_matches,
    model_matches,
    qarray,
)
from workbench.worstcase.certify.adaptive.recheck import (
    PRECISION,
    certified,
    passed,
    rounding_terms,
)
from workbench.worstcase.certify.certificate import (
    CHECK_FAILED,
    DIVERGES,
    NOT_APPLICABLE,
    NOT_CONVERGED,
    NOT_VALIDATED,
    SOLVER_FAILED,
    UNSTABLE,
    BoundCertificate,
    Failed,
    Recheck,
)
from workbench.worstcase.linear.bounds import exp_integral, power_rows
from workbench.worstcase.problem import WorstCaseProblem
from workbench.worstcase.validated.l1 import float_up, l1_chunks

__all__ = ["METHOD", "WINDOWS", "recheck_windowed", "windowed_bound", "windowed_map"]

METHOD = "windowed_excursion"
#: Window counts tried in turn: the finer cut only where the coarser one does not close (it
#: costs twice the validated norms and storage pieces).
WINDOWS = (8, 16)
C_GRID = (0.9, 0.5)
INFLATE = 1e-4
MAX_ITER = 400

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
)


@dataclass(frozen=True)
class WindowFailed(Failed):
    """A :class:`Failed` of the windowed fixed point, with the first window that diverged."""

    window: int = -1


#: A finer cut is tried only when the coarser one diverged no earlier than this share of its
#: windows: a fixed point that leaves early is not saved by finer windows (measured on the
#: paper study), and each attempt costs seconds.
LATE = 0.75
#: Float re-centrings tried from the best claim (:func:`_recentred`): the tightest is kept,
#: and a further one is tried only after one that tightened the bound by more than
#: RECENTRE_GAIN.
RECENTRE = 2
RECENTRE_GAIN = 2e-3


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


def _max(a: Any, b: Any) -> Any:
    return a.max(b) if isinstance(a, arb) else max(a, b)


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
        tot = zero
        for q in range(m.m):
            ch = w.chunks[name][q]
            for j in range(k + 1):
                tot = tot + ch[j] * U[k - j][q]
            if w.corr is not None:
                tot = tot + w.corr[name][q] * U[k][q]
        return tot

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


# ------------------------------------------------------------------ float search


def chunks_float(
    model: AdaptiveModel, horizon: float, windows: int
) -> dict[str, list[list[float]]]:
    """Floating-point chunk norms :math:`c_m` of every output-input channel (trapezoid rule)."""
    eig = np.linalg.eigvals(model.Af)
    fastest = float(np.max(np.abs(eig))) if eig.size else 1.0
    per = int(max(4000, math.ceil(horizon * fastest * 50 / windows)))
    count = per * windows
    step = horizon / count
    ad, _ = exp_integral(model.Af, step)
    out: dict[str, list[list[float]]] = {nm: [] for nm in model.outputs_f}
    for q in range(model.m):
        b = model.Bf[:, q]
        states = power_rows(ad, b, count + 1) if np.any(b != 0) else None
        for name, (C, D) in model.outputs_f.items():
            if states is None:
                out[name].append([abs(float(D[q]))] + [0.0] * (windows - 1))
                continue
            hv = np.abs(states @ C)
            ch = []
            for j in range(windows):
                seg = hv[j * per : (j + 1) * per + 1]
                ch.append(step * (seg.sum() - 0.5 * (seg[0] + seg[-1])))
            ch[0] += abs(float(D[q]))
            out[name].append(ch)
    return out


def _decay(alpha: Any, h: Any, windows: int, *, ball: bool) -> list[Any]:
    out = []
    for j in range(windows):
        if ball:
            a = arb(alpha)
            out.append(((-a * j * h).exp() - (-a * (j + 1) * h).exp()) / a)
        else:
            out.append((math.exp(-alpha * j * h) - math.exp(-alpha * (j + 1) * h)) / alpha)
    return out


def _iterate(w: Windowed, dbar: float, scale: float) -> list[list[float]] | WindowFailed:
    """Least fixed point of the float map from zero, or why it does not close."""
    na = len(w.model.active)
    x = [[0.0] * (na + 2) for _ in range(w.windows)]
    for it in range(MAX_ITER):
        new, _ = windowed_map(w, x, dbar, ball=False)
        arr = np.asarray(new, float)
        out = (
            ~np.all(np.isfinite(arr), axis=1)
            | np.any(arr[:, :na] > 10 * scale, axis=1)
            | np.any(arr[:, na:] > 1e6, axis=1)
        )
        if np.any(out):
            last = arr
            k = int(np.argmax(out))  # the first window that left the bounded region
            return WindowFailed(
                DIVERGES,
                window=k,
                reason=f"windowed fixed point diverges after {it + 1} iterations, first in window "
                f"{k + 1} of {w.windows} (t in [{k * w.horizon / w.windows:.3g}, "
                f"{(k + 1) * w.horizon / w.windows:.3g}] s): delta = "
                f"{np.array2string(last[k, :na], precision=3)}",
            )
        if np.all(np.abs(arr - np.asarray(x)) <= 1e-13 * (np.abs(arr) + 1e-300)):
            return new
        x = new
    return WindowFailed(NOT_CONVERGED, f"windowed fixed point not reached in {MAX_ITER} iterations")


def _solve_rates(
    w: Windowed, solver: RateSolver, U: np.ndarray, X: float
) -> dict[tuple[str, int], Rates] | Failed:
    rates = {}
    for nm in w.model.phi_names():
        for sign in (1, -1):
            got = solver.solve(nm, sign, U, X)
            if got is None:
                why = ""
                if solver.violated is not None:
                    why = (
                        f" (the solver's answer violates it by {solver.violated:.1e} relative "
                        "in floats: the exact check would refuse it)"
                    )
                return Failed(
                    SOLVER_FAILED,
                    f"dissipation LMI for {'+' if sign > 0 else '-'}int "
                    f"y {nm} on {w.windows} pieces not solved{why}",
                )
            rates[(nm, sign)] = Rates(*got)
    return rates


def _search_c(
    problem: WorstCaseProblem, c: float, windows: int, centre: np.ndarray | None = None
) -> tuple[Windowed, list[list[float]], dict[str, Any], np.ndarray, float] | Failed:
    """Model, multipliers and a strict post-fixed point of the windowed map for one ``c``
    (with the loop frozen at *centre* instead of ``theta(0)`` when given)."""
    dbar, T = float(problem.dbar), float(problem.horizon)
    model = build_model(problem.loop, Fraction(c).limit_denominator(1000), centre=centre)
    if isinstance(model, Failed):
        return model
    if not np.all(np.linalg.eigvals(model.Af).real < 0):
        return Failed(UNSTABLE, f"the transformed frozen loop is unstable at c = {c}")
    PL, alpha = lyapunov_weight(model.Af)
    if not alpha > 0:
        return Failed(UNSTABLE, "the frozen loop has no decay rate alpha > 0")
    bnorm = [math.sqrt(max(0.0, float(b @ PL @ b))) for b in model.Bf.T]
    w = Windowed(
        model=model,
        windows=windows,
        horizon=T,
        chunks=chunks_float(model, T, windows),
        bnorm=bnorm,
        decay=_decay(alpha, T / windows, windows, ball=False),
        rates={},
        offset=None if centre is None else [float(v) for v in model.centre_offset],
    )
    solver = RateSolver(model, PL, horizon=T, segments=windows)
    scale = 1.0 + float(np.max(np.abs(model.theta0)))
    tau = (1 - math.exp(-alpha * T)) / alpha
    best: tuple[dict, list[list[float]], float] | None = None
    why: Failed | None = None
    U = np.array([dbar, 1e-2 * dbar, 0.0])
    for _round in range(3):
        if model.smc:
            U[2] = float(rho_of(model, float(sum(w.chunks["s"][0])) * dbar, ball=False))
        X = tau * float(np.dot(bnorm, U))
        rates = _solve_rates(w, solver, U, X)
        if isinstance(rates, Failed):
            why = rates
            break
        w.rates = rates
        got = _iterate(w, dbar, scale)
        if isinstance(got, Failed):
            why = got
            if best is None:
                U[1] *= 10  # a larger psi weight: the multipliers then favour the psi channel
                continue
            break
        _, info = windowed_map(w, got, dbar, ball=False)
        Y = max(info["Y"])
        if best is not None and Y >= best[2] * (1 - 1e-4):
            break
        best = (rates, got, Y)
        na = len(model.active)
        last = got[-1]
        U = np.array([dbar, last[na + 1], float(rho_of(model, last[na], ball=False))])
    if best is None:
        return why or Failed(DIVERGES, "windowed fixed point does not close")
    w.rates = best[0]
    claimed = best[1]
    for _ in range(MAX_ITER):
        image, _ = windowed_map(w, claimed, dbar, ball=False)
        nxt = [[(1 + INFLATE) * v + 1e-30 * (1.0 + dbar) for v in row] for row in image]
        done = np.all(np.abs(np.asarray(nxt) - np.asarray(claimed)) <= 1e-12 * np.abs(nxt))
        claimed = nxt
        if done:
            break
    image, info = windowed_map(w, claimed, dbar, ball=False)
    if not np.all(np.asarray(image) < np.asarray(claimed)):
        return Failed(DIVERGES, "no strict post-fixed point of the windowed map")
    return w, claimed, info, PL, alpha


def _candidate(
    problem: WorstCaseProblem,
    w: Windowed,
    claimed: list[list[float]],
    info: dict[str, Any],
    PL: np.ndarray,
    alpha: float,
    scan: list[dict[str, Any]],
    wall: float,
) -> BoundCertificate:
    m = w.model
    arrays: dict[str, np.ndarray] = {"claimed": np.asarray(claimed, float), "P_L": PL}
    for (nm, sign), r in w.rates.items():
        key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
        arrays[f"P_{key}"] = r.P
        arrays[f"lam_{key}"] = np.asarray(r.lam, float)
        arrays[f"nu_{key}"] = np.asarray(r.nu, float)
    details = {
        "c": str(m.c),
        "alpha": str(Fraction(alpha)),
        "windows": w.windows,
        "active": list(m.active),
        "dbar": problem.dbar,
        "horizon_s": problem.horizon,
        "peak_per_window": [float(v) for v in info["Y"]],
        "scan": scan,
        "argument": (
            "[0, T] in equal windows; per window claimed bounds on theta - theta(0), s, psi; "
            "outputs bounded by l1 chunks over the piecewise-constant input envelope, the "
            "adaptation integrals by exact-checked dissipation LMIs with one storage piece per "
            "window; a strict post-fixed point closes the first-exit bootstrap"
        ),
        "search_wall_s": wall,
    }
    if m.centre is not None:
        details["centre"] = [float(v) for v in m.centre]
    return BoundCertificate(
        bound=float(max(info["Y"])),
        certified=False,
        method=METHOD,
        assumptions=ASSUMPTIONS,
        arrays=arrays,
        details=details,
    )


# ------------------------------------------------------------------ validated re-check


def _chunks_validated(
    model: AdaptiveModel, T: float, W: int
) -> dict[str, list[list[arb]]] | Failed:
    """Chunk norms enclosed from above, each channel from one validated partition of
    :math:`[0, T]` (:func:`~workbench.worstcase.validated.l1.l1_chunks`)."""
    out: dict[str, list[list[arb]]] = {}
    seen: dict[tuple[bytes, int, float], list[arb]] = {}
    for name, (C, D) in model.outputs_f.items():
        rows = []
        for q in range(model.m):
            b = model.Bf[:, q]
            key = (np.asarray(C, float).tobytes(), q, float(D[q]))
            if key in seen:
                rows.append(seen[key])
                continue
            if not np.any(b != 0):
                ch = [abs(arb(float(D[q])))] + [arb(0)] * (W - 1)
            else:
                got = l1_chunks(model.Af, b, C, float(D[q]), horizon=T, windows=W)
                if isinstance(got, str):
                    return Failed(
                        NOT_VALIDATED,
                        f"validated l1 chunks of {name} <- {model.inputs[q]} on [0, {T:.4g}]: "
                        f"{got}",
                    )
                ch = [arb(v) for v in got]
            seen[key] = ch
            rows.append(ch)
        out[name] = rows
    return out


def recheck_windowed(problem: WorstCaseProblem, cert: BoundCertificate) -> Recheck:
    """Independent validated re-check of a windowed certificate (module docstring)."""
    t0 = time.perf_counter()
    d, arr = cert.details, cert.arrays
    if cert.bound is None or "windows" not in d or "claimed" not in arr:
        return Recheck.failed(NOT_APPLICABLE, "the certificate carries no windowed claim")
    if abs(problem.dbar - d.get("dbar", -1)) > 0 or problem.horizon != d.get("horizon_s"):
        return Recheck.failed(NOT_APPLICABLE, "the certificate is for another dbar or horizon")
    differs = model_matches(problem.loop)
    if differs is not None:
        return Recheck.failed(differs.status, differs.reason)
    centre = None
    if d.get("centre") is not None:
        centre = np.asarray(d["centre"], float)
        if centre.shape != np.shape(problem.loop.setup["controller"]["theta0"]) or not np.all(
            np.isfinite(centre)
        ):
            return Recheck.failed(CHECK_FAILED, "the certificate's centre has the wrong shape")
        moved = centre_matches(problem.loop, centre)
        if moved is not None:
            return Recheck.failed(moved.status, moved.reason)
    model = build_model(problem.loop, Fraction(d["c"]), centre=centre)
    if isinstance(model, Failed):
        return Recheck.failed(model.status, model.reason)
    if list(model.active) != list(d["active"]):
        return Recheck.failed(NOT_APPLICABLE, "the certificate's active regressors differ")
    W = int(d["windows"])
    na = len(model.active)
    claimed_f = np.asarray(arr["claimed"], float)
    if claimed_f.shape != (W, na + 2) or not np.all(np.isfinite(claimed_f)):
        return Recheck.failed(CHECK_FAILED, "the claimed window bounds have the wrong shape")
    PL, alpha = arr["P_L"], Fraction(d["alpha"])
    lyap = check_lyapunov([model.A, qarray(model.Af)], PL, float(alpha))
    if isinstance(lyap, Failed):
        return Recheck.failed(lyap.status, lyap.reason)
    T = float(problem.horizon)
    rates: dict[tuple[str, int], Rates] = {}
    for nm in model.phi_names():
        for sign in (1, -1):
            key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
            P, lam, nu = arr[f"P_{key}"], arr[f"lam_{key}"], arr[f"nu_{key}"]
            if np.asarray(lam).shape[0] != W or not check_rate(model, nm, sign, P, lam, nu, PL, T):
                return Recheck.failed(
                    CHECK_FAILED, f"dissipation inequality for {key} fails the exact check"
                )
            rates[(nm, sign)] = Rates(P, lam, nu)
    old = ctx.prec
    ctx.prec = PRECISION
    try:
        chunks = _chunks_validated(model, T, W)
        if isinstance(chunks, Failed):
            return Recheck.failed(chunks.status, chunks.reason)
        corr, _ = rounding_terms(model, PL, alpha, T, lyap["mu"], lyap["Lam"])
        Pq = qarray(PL)
        Pq = (Pq + Pq.T) * Fraction(1, 2)
        bnorm = [
            qball(max(Fraction(0), model.B[:, q] @ Pq @ model.B[:, q])).sqrt()
            for q in range(model.m)
        ]
        hq = qball(Fraction(T) / W)
        decay = []
        a = qball(alpha)
        for j in range(W):
            decay.append(((-a * j * hq).exp() - (-a * (j + 1) * hq).exp()) / a)
        offset = None
        if centre is not None:  # theta(0) - centre, exact
            theta0 = problem.loop.setup["controller"]["theta0"]
            offset = [qball(Fraction(float(theta0[i])) - Fraction(centre[i])) for i in model.active]
        w = Windowed(model, W, qball(Fraction(T)), chunks, bnorm, decay, rates, corr, offset)  # type: ignore[arg-type]
        claimed = [[arb(float(v)) for v in row] for row in claimed_f]
        new, info = windowed_map(w, claimed, arb(problem.dbar), ball=True)
        # the map's running maximum makes a decreasing claim count as its envelope: demand the
        # claim itself be non-decreasing, so that it is what was proven
        mono = all(
            claimed_f[k + 1][i] >= claimed_f[k][i] for k in range(W - 1) for i in range(na + 2)
        )
        below = all(
            n < c for nr, cr in zip(new, claimed, strict=True) for n, c in zip(nr, cr, strict=True)
        )
        if not (mono and below):
            return Recheck.failed(
                CHECK_FAILED, "the claimed window bounds are not a strict post-fixed point"
            )
        peak_ball = info["Y"][0]
        for v in info["Y"][1:]:
            peak_ball = peak_ball.max(v)
        return passed(problem, model, float_up(peak_ball), info["delta"], t0)
    finally:
        ctx.prec = old


# ------------------------------------------------------------------ the public entry


def windowed_bound(
    problem: WorstCaseProblem,
    *,
    windows: tuple[int, ...] = WINDOWS,
    c_grid: tuple[float, ...] = C_GRID,
    centred: bool = True,
) -> BoundCertificate:
    """Certified bound of an ``mrac``/``mrac_smc`` problem by the windowed argument.

    For each window count of *windows* in turn (until one certifies) the float search tries
    the loop-transformation factors ``c`` of *c_grid* in turn until one closes (``mrac_smc``;
    ``mrac`` has none; the finer counts only the first ``c``) and hands the closing claim to
    :func:`recheck_windowed`; ``certified`` only when that passes, else ``bound`` is None with
    the reason of every count and ``c`` tried. With *centred* (default) the best claim is
    also searched with the loop frozen at the centre of the range it proves for theta
    (:func:`_recentred`); the candidates are re-checked tightest first (the centred one when
    it is tighter in floats) and the first that passes is kept; every attempt is in
    ``details["scan"]``.
    """
    t0 = time.perf_counter()
    if problem.controller not in ("mrac", "mrac_smc"):
        return BoundCertificate.none(METHOD, f"not an adaptive loop: {problem.controller}")
    smc = bool(problem.loop.setup["controller"]["smc"]["enabled"])
    smc = smc and float(problem.loop.setup["controller"]["smc"]["eta"]) > 0
    grid = c_grid if smc else (0.0,)
    scan: list[dict[str, Any]] = []
    reasons: list[str] = []
    late = True  # whether the last cut diverged late enough for a finer one to be tried
    for n_count, count in enumerate(windows):
        if not late:
            reasons.append(
                f"{count} windows not tried: the fixed point on {windows[n_count - 1]} windows "
                f"diverges before {LATE:.0%} of the horizon"
            )
            break
        late = False
        found: list[tuple[float, Any]] = []
        # a finer cut only at the first c; a further c only where the ones before found none
        # (on the paper study c = 0.9 closed tighter than 0.5 at every dbar)
        for c in grid[:1] if n_count else grid:
            if found:
                break
            got = _search_c(problem, c, count)
            if isinstance(got, Failed):
                late = late or (isinstance(got, WindowFailed) and got.window >= LATE * count)
                reasons.append(f"{count} windows, c = {c}: {got.reason}")
                scan.append({"windows": count, "c": c, "peak": None, "reason": got.reason})
                continue
            peak = float(max(got[2]["Y"]))
            scan.append({"windows": count, "c": c, "peak": peak, "reason": None})
            found.append((peak, got))
        found.sort(key=lambda f: f[0])
        if centred and found:  # the centred claim first when it is tighter in floats
            found = sorted(_recentred(problem, found[0], count, scan) + found, key=lambda f: f[0])
        for peak, (w, claimed, info, PL, alpha) in found:
            wall = time.perf_counter() - t0
            cert = _candidate(problem, w, claimed, info, PL, alpha, scan, wall)
            check = recheck_windowed(problem, cert)
            if not (check.ok and check.bound is not None):
                reasons.append(f"{count} windows: validated re-check failed: {check.reason}")
                continue
            cand: dict[str, float | None] = {
                f"{METHOD} (float)": peak if problem.objective in ("peak", "final") else None,
                METHOD: check.bound,
            }
            return certified(cert, check, method=METHOD, assumptions=ASSUMPTIONS, candidates=cand)
    return BoundCertificate.none(METHOD, "; ".join(reasons) or "no candidate")


def _recentred(
    problem: WorstCaseProblem, plain: tuple[float, Any], count: int, scan: list[dict[str, Any]]
) -> list[tuple[float, Any]]:
    """The float search with the loop frozen at the centre of the range of theta(T) that the
    *plain* claim ``(peak, search)`` proves: ``[(peak, search)]`` when it is tighter, else ``[]``.

    The adaptation moves theta mostly one way (theta_1 only down on the paper study), so the
    centre of the proven range halves the largest excursion the frozen loop must carry. The
    search re-centres up to :data:`RECENTRE` times (each time at the centre of the range the
    last one proves) while its bound tightens by more than :data:`RECENTRE_GAIN`; every try is
    in *scan*. Nothing here is proven: the caller re-checks what it keeps.
    """
    floor, (w, _claimed, source, _PL, _alpha) = plain
    m = w.model
    best: tuple[float, Any] | None = None
    for _ in range(RECENTRE):
        centre = np.asarray(m.theta0, float).copy()
        for j, i in enumerate(m.active):
            lo, hi = source["range"][j]
            centre[i] = m.theta0[i] + 0.5 * (float(lo) + float(hi))
        got = _search_c(problem, float(m.c), count, centre)
        entry: dict[str, Any] = {"windows": count, "c": float(m.c), "centre": centre.tolist()}
        if isinstance(got, Failed):
            scan.append({**entry, "peak": None, "reason": got.reason})
            break
        peak = float(max(got[2]["Y"]))
        scan.append({**entry, "peak": peak, "reason": None})
        if peak >= floor:
            break
        gain = peak < floor * (1 - RECENTRE_GAIN)
        best, source, floor = (peak, got), got[2], peak
        if not gain:
            break
    return [] if best is None else [best]
