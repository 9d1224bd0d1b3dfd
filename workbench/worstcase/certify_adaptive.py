r"""Certified finite-horizon worst-case bounds for the adaptive loops ``mrac`` and ``mrac_smc``.

The argument (``method = "excursion_fixed_point"``)
----------------------------------------------------
With :math:`\tilde\theta = \theta - \theta(0)` and :math:`\psi = \tilde\theta^T\varphi`, the loop is
*exactly* the linear system :math:`\dot\zeta = A\zeta + B_d d + B_\psi\psi + B_r r`
(:mod:`workbench.worstcase.certify_adaptive_model`: the frozen loop at :math:`\theta(0)`, eq 24's
transformation :math:`\zeta = z - B_v\psi`, and for ``mrac_smc`` the loop transformation
:math:`-\eta\tanh(a s) = -c\eta a\, s + r`). Outputs ``y``, ``s``, :math:`\varphi_i` are linear in
:math:`(\zeta, \psi)`. Suppose that on :math:`[0, t]` (:math:`t \le T`)

.. math::

    |\tilde\theta_i| \le \delta_i, \qquad |s| \le S, \qquad |\psi| \le \Psi .

Then :math:`|r| \le \rho = \max_{|s|\le S}|c\eta a s - \eta\tanh(a s)|`, and with
:math:`U = (\bar d, \Psi, \rho)` and :math:`L_{o,k}` the l1 norm over :math:`[0, T]` of the
channel from input *k* to output *o* (plus its feed-through),

.. math::

    |\varphi_i| \le \Phi_i = \textstyle\sum_k L_{\varphi_i,k} U_k, \quad
    |\psi| \le \Psi' = \sum_i \delta_i\Phi_i, \quad
    |s| \le S' = \sum_k L_{s,k} U_k, \quad
    |y| \le Y = \sum_k L_{y,k} U_k,

and, since :math:`\tilde\theta_i(t) = -\mathrm{sgn}(\rho^*)\Gamma_i\int_0^t y\varphi_i`, the
dissipation certificates of :mod:`workbench.worstcase.certify_adaptive_lmi` give
:math:`|\tilde\theta_i(t)| \le \delta_i' = \Gamma_i\max_\pm
[T\sum_k\lambda^\pm_{i,k}U_k^2 + \nu^\pm_i X_P^2]` (this keeps the sign cancellations of
:math:`y\varphi_i` that the naive :math:`\Gamma_i T\sup|\varphi_i|\sup|y|` throws away). If the
claimed :math:`(\delta, S, \Psi)` satisfies :math:`\delta' < \delta`, :math:`S' < S`,
:math:`\Psi' < \Psi` strictly, the assumed bounds can never be reached first (all signals are
continuous and start at 0, and each derived bound on :math:`[0, t]` only uses the input on
:math:`[0, t]`), so they hold on all of :math:`[0, T]` for every measurable
:math:`|d(t)| \le \bar d`, the solution exists there, and :math:`\sup_{t \le T}|y| \le Y`,
:math:`|\theta_i(t) - \theta_i(0)| \le \delta_i'`. The claimed point is found by iterating the
(monotone) map from zero to its least fixed point and inflating it slightly; ``c`` is scanned.

Validation (:func:`recheck_adaptive`)
-------------------------------------
Independent of the search: the model is rebuilt exactly from the loop's setup and compared with
its CasADi right-hand side; every matrix inequality (each dissipation certificate and the
Lyapunov weight) is decided in exact rational arithmetic on the exact model; every l1 norm is a
validated ball-arithmetic bound (:func:`workbench.worstcase.validated.l1_upper`) of the float
model plus a proven bound on the difference to the exact model; the map is evaluated in arb
balls. Only then is ``certified`` true.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from flint import arb, ctx, fmpq

from workbench.worstcase.bounds import _powers, _psi
from workbench.worstcase.certificate import BoundCertificate
from workbench.worstcase.certify_adaptive_lmi import (
    SEGMENTS,
    RateSolver,
    check_lyapunov,
    check_rate,
    lyapunov_weight,
    node_values,
    state_coefficients,
)
from workbench.worstcase.certify_adaptive_model import AdaptiveModel, build_model, mismatch
from workbench.worstcase.problem import WorstCaseProblem

METHOD = "excursion_fixed_point"
C_GRID = (0.0, 0.5, 0.8, 0.9, 1.0)
MAX_ITER = 400
PSI_GUESSES = (1e-2, 1e-1, 1e-3)
HOPELESS = "already with psi = 0 the dissipation bound puts theta past 10 |theta(0)|"
INFLATE = 1e-4
MISMATCH_TOL = 1e-9
PRECISION = 128

ASSUMPTIONS = (
    "d measurable with |d(t)| <= dbar on [0, T]; r = 0; the loop starts at rest with "
    "theta(0) = mrac.theta0",
    "the loop equals the exact rational model rebuilt from its setup (checked against the "
    "CasADi right-hand side at random states)",
    "theta - theta(0) is bounded by a strict post-fixed point of the excursion map (bootstrap "
    "over [0, T]); y, s, phi bounded by l1 norms of the transformed linear loop",
    "the adaptation integrals int y phi_i bounded by dissipation inequalities with a "
    "sign-indefinite storage, checked in exact rational arithmetic",
)


@dataclass(frozen=True, eq=False)
class Rates:
    """Dissipation multipliers for one regressor and one sign of :math:`\\int y\\varphi_i`."""

    P: np.ndarray
    lam: np.ndarray
    nu: np.ndarray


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


def rho_float(model: AdaptiveModel, S: float) -> float:
    """:math:`\\max_{|s|\\le S}|c\\eta a s - \\eta\\tanh(a s)|` (floats)."""
    if not model.smc:
        return 0.0
    eta, c, X = float(model.eta), float(model.c), float(model.a) * S
    vals = [abs(c * X - math.tanh(X))]
    if 0 < c < 1:
        xs = math.atanh(math.sqrt(1 - c))
        if xs < X:
            vals.append(abs(c * xs - math.tanh(xs)))
    return eta * max(vals)


def _q(x: Fraction) -> arb:
    return arb(fmpq(x.numerator, x.denominator))


def rho_ball(model: AdaptiveModel, S: arb) -> arb:
    """The same maximum as an arb ball: endpoint and the one interior critical point."""
    if not model.smc:
        return arb(0)
    eta, c, a = _q(model.eta), _q(model.c), _q(model.a)
    X = a * S
    best = abs(c * X - X.tanh())
    if 0 < model.c < 1:
        xs = (1 - c).sqrt().atanh()
        if not xs >= X:  # the critical point may lie inside [0, X]: include it
            best = best.max(abs(c * xs - xs.tanh()))
    return eta * best


def _max(a: Any, b: Any) -> Any:
    """Maximum of two floats or two arb balls (a ball containing both maxima)."""
    return a.max(b) if isinstance(a, arb) else max(a, b)


def _step(s: Search, x: Any, dbar: Any, horizon: Any, *, ball: bool) -> tuple[Any, dict[str, Any]]:
    """One application of the excursion map; ``x = (delta_active..., S, Psi)``."""
    m = s.model
    na = len(m.active)
    delta, S, Psi = x[:na], x[na], x[na + 1]
    rho = rho_ball(m, S) if ball else rho_float(m, float(S))
    U = [dbar, Psi, rho]

    def lin(row: Any) -> Any:
        return row[0] * U[0] + row[1] * U[1] + row[2] * U[2]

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
            U2 = [U[0] ** 2, U[1] ** 2, U[2] ** 2]
            for val in node_values(lam, nu, U2, X**2, horizon):
                worst = _max(worst, val)
        gam = arb(float(m.gamma[j])) if ball else m.gamma[j]
        d_new.append(gam * worst)
    new = [*d_new, S_new, Psi_new]
    rho_new = rho_ball(m, S_new) if ball else rho_float(m, float(S_new))
    Y = s.table["y"][0] * dbar + s.table["y"][1] * Psi_new + s.table["y"][2] * rho_new
    return new, {"Y": Y, "Phi": Phi, "rho": rho_new, "delta": d_new, "S": S_new, "Psi": Psi_new}


def _fixed_point(s: Search, dbar: float, horizon: float) -> tuple[np.ndarray, dict] | str:
    """Least fixed point from zero, or why it does not close."""
    na = len(s.model.active)
    x = np.zeros(na + 2)
    scale = 1.0 + float(np.max(np.abs(s.model.theta0)))
    for it in range(MAX_ITER):
        new, info = _step(s, x, dbar, horizon, ball=False)
        new = np.asarray(new, float)
        if not np.all(np.isfinite(new)) or np.any(new[:na] > 10 * scale) or new[na + 1] > 1e6:
            return (
                f"excursion fixed point diverges: delta = {np.array2string(new[:na], precision=3)}"
                f" after {it + 1} iterations (theta(0) has size {scale - 1:.3g})"
                + (f"; {HOPELESS}" if it == 0 else "")
            )
        if np.all(np.abs(new - x) <= 1e-13 * (np.abs(new) + 1e-300)):
            return new, info
        x = new
    return f"excursion fixed point not reached in {MAX_ITER} iterations: delta = {x[:na]}"


# ------------------------------------------------------------------ float search


def l1_float(model: AdaptiveModel, horizon: float) -> dict[str, np.ndarray]:
    """Floating-point l1 norms (plus feed-through) of every output-input channel.

    Trapezoidal rule on a grid that resolves the fastest pole 50 times per radian; only the
    search uses these (the re-check uses validated norms, and the claimed point is inflated).
    """
    eig = np.linalg.eigvals(model.Af)
    fastest = float(np.max(np.abs(eig))) if eig.size else 1.0
    count = int(max(40000, math.ceil(horizon * fastest * 50)))
    step = horizon / count
    ad, _ = _psi(model.Af, step)
    out: dict[str, np.ndarray] = {name: np.zeros(3) for name in model.outputs_f}
    for k in range(3):
        b = model.Bf[:, k]
        states = _powers(ad, b, count + 1) if np.any(b != 0) else None
        for name, (C, D) in model.outputs_f.items():
            if states is None:
                out[name][k] = abs(float(D[k]))
                continue
            h = np.abs(states @ C)
            out[name][k] = step * (h.sum() - 0.5 * (h[0] + h[-1])) + abs(float(D[k]))
    return out


def _solve_rates(s: Search, solver: RateSolver, U: np.ndarray) -> str | None:
    """Multipliers for every regressor and sign at the weights *U* (into ``s.rates``)."""
    X = float(s.xcoef @ U)
    rates: dict[tuple[str, int], Rates] = {}
    for nm in s.model.phi_names():
        for sign in (1, -1):
            got = solver.solve(nm, sign, U, X)
            if got is None:
                return f"dissipation LMI for {'+' if sign > 0 else '-'}int y {nm} not solved"
            rates[(nm, sign)] = Rates(*got)
    s.rates = rates
    return None


def search_c(
    loop: Any,
    c: float,
    dbar: float,
    horizon: float,
    *,
    segments: int = 1,
    guesses: tuple[float, ...] = PSI_GUESSES,
    rounds: int = 2,
) -> Search | str:
    """Model, multipliers and a strict post-fixed point for one loop-transformation ``c``.

    *segments* is the number of pieces of the time-varying storage (1: affine in t); the
    first multipliers are solved at the weights ``Psi = guess * dbar`` for the first of
    *guesses* whose fixed point closes, then re-solved at most *rounds* times at the weights of
    the fixed point found.
    """
    model = build_model(loop, Fraction(c).limit_denominator(1000))
    if isinstance(model, str):
        return model
    if not np.all(np.linalg.eigvals(model.Af).real < 0):
        return f"the transformed frozen loop is unstable at c = {c}"
    PL, alpha = lyapunov_weight(model.Af)
    s = Search(
        model=model,
        table=l1_float(model, horizon),
        PL=PL,
        alpha=alpha,
        xcoef=state_coefficients(model.Bf, PL, alpha, horizon),
        rates={},
    )
    rho0 = rho_float(model, float(s.table["s"][0]) * dbar) if model.smc else 0.0
    solver = RateSolver(model, PL, horizon=horizon, segments=segments)
    best: tuple[np.ndarray, dict] | None = None
    best_rates: dict[tuple[str, int], Rates] = {}
    for guess in (
        *guesses,
        *PSI_GUESSES,
    ):  # first weights for the multipliers: a guess of Psi / dbar
        why = _solve_rates(s, solver, np.array([dbar, guess * dbar, rho0]))
        if why:
            s.reason = why
            return s
        got = _fixed_point(s, dbar, horizon)
        if isinstance(got, str):
            s.reason = got
            if HOPELESS in got:  # the disturbance alone already moves theta too far
                s.hopeless = True
                return s
            continue
        best, best_rates = got, s.rates
        break
    if best is None:
        return s
    na = len(model.active)
    for _round in range(rounds):  # re-solve the multipliers at the fixed point's weights
        x = best[0]
        why = _solve_rates(s, solver, np.array([dbar, x[na + 1], rho_float(model, x[na])]))
        again = None if why else _fixed_point(s, dbar, horizon)
        if again is None or isinstance(again, str) or again[1]["Y"] >= best[1]["Y"] * (1 - 1e-4):
            break
        best, best_rates = again, s.rates
    s.rates, s.reason = best_rates, None
    x, info = best
    # a strict post-fixed point: the least fixed point of (1 + INFLATE) F + tiny, from x
    claimed = x
    for _ in range(MAX_ITER):
        image, _ = _step(s, claimed, dbar, horizon, ball=False)
        nxt = (1 + INFLATE) * np.asarray(image, float) + 1e-30 * (1.0 + dbar)
        if np.all(np.abs(nxt - claimed) <= 1e-12 * np.abs(nxt)):
            claimed = nxt
            break
        claimed = nxt
    new, info = _step(s, claimed, dbar, horizon, ball=False)
    if not np.all(np.asarray(new) < claimed):
        s.reason = (
            "no strict post-fixed point: the excursion map is not contracting there "
            f"(claimed {np.array2string(claimed, precision=6)}, "
            f"image {np.array2string(np.asarray(new), precision=6)})"
        )
        return s
    s.claimed = claimed
    s.values = {
        k: (np.asarray(v, float).tolist() if k in ("Phi", "delta") else float(v))
        for k, v in info.items()
    }
    return s


# ------------------------------------------------------------------ validated re-check


def _l1_validated(model: AdaptiveModel, horizon: float) -> dict[str, list[arb]] | str:
    try:
        from workbench.worstcase.validated import l1_upper
    except ImportError:  # pragma: no cover - the validated module ships with the package
        return "validated l1 norms (workbench.worstcase.validated) are not available"
    out: dict[str, list[arb]] = {}
    for name, (C, D) in model.outputs_f.items():
        row = [arb(0), arb(0), arb(0)]
        for k in range(3):
            if np.any(model.Bf[:, k] != 0) or D[k] != 0:
                got = l1_upper(model.Af, model.Bf[:, k], C, float(D[k]), horizon=horizon)
                if not got.certified or got.upper is None:
                    return f"validated l1 norm of {name} <- {('d', 'psi', 'r')[k]}: {got.reason}"
                row[k] = arb(got.upper)
        out[name] = row
    return out


def _frob(M: np.ndarray) -> arb:
    """Upper ball for the Frobenius norm of an exact array."""
    total = Fraction(0)
    for v in np.ravel(M):
        total += v * v
    return _q(total).sqrt()


def _rounding(
    model: AdaptiveModel,
    PL: np.ndarray,
    alpha: Fraction,
    horizon: float,
    mu: Fraction,
    lam_up: Fraction,
) -> tuple[dict[str, list[arb]], list[arb]]:
    r"""Proven extra l1 per channel for the float model's rounding, and the state coefficients.

    With :math:`E = ` exact minus float data, the exact state obeys the float system driven by the
    extra input :math:`w = E_A\zeta + E_B u`; in the :math:`P_L` norm
    :math:`\|\zeta\|_{P_L} \le \tau\sum_k\|B_k\|_{P_L}U_k`,
    :math:`\tau = (1 - e^{-\alpha T})/\alpha`, and each output gains at most
    :math:`\frac{|C|}{\sqrt\mu}\tau\sqrt\Lambda(\frac{\|E_A\|_F}{\sqrt\mu} X_P + \|E_B\|U)
    + \frac{\|E_C\|}{\sqrt\mu}X_P + |E_D| U`.
    """
    from workbench.worstcase.certify_adaptive_model import qarray

    a = _q(alpha)
    tau = (1 - (-a * arb(horizon)).exp()) / a
    Pq = qarray(PL)
    Pq = (Pq + Pq.T) * Fraction(1, 2)
    xco = []
    for k in range(3):
        b = model.B[:, k]
        xco.append(tau * _q(max(Fraction(0), b @ Pq @ b)).sqrt())
    smu, slam = _q(mu).sqrt(), _q(lam_up).sqrt()
    from workbench.worstcase.certify_adaptive_model import qarray as qa

    EA = _frob(model.A - qa(model.Af))
    EB = [_frob(model.B[:, k] - qa(model.Bf[:, k])) for k in range(3)]
    corr: dict[str, list[arb]] = {}
    for name, (C, D) in model.outputs.items():
        Cf, Df = model.outputs_f[name]
        EC = _frob(C - qa(Cf))
        cf = _frob(qa(Cf))
        row = []
        for k in range(3):
            w = slam * (EA * xco[k] / smu + EB[k])
            ED = abs(_q(D[k] - Fraction(float(Df[k]))))
            row.append(cf / smu * tau * w + EC / smu * xco[k] + ED)
        corr[name] = row
    return corr, xco


def recheck_adaptive(problem: WorstCaseProblem, cert: BoundCertificate) -> dict[str, Any]:
    """Independent validated re-check of an adaptive certificate.

    Returns
    -------
    dict
        ``ok`` (bool), ``reason`` (when not ok), ``peak`` (proven upper bound on
        :math:`\\sup_{t\\le T}|y|`), ``delta`` (proven bounds on
        :math:`|\\theta_i - \\theta_i(0)|`, one per entry of theta), ``bound`` (the problem's
        objective) and ``wall_s``.
    """
    t0 = time.perf_counter()
    fail = {"ok": False, "bound": None}
    d = cert.details
    arr = cert.arrays
    if cert.bound is None or "c" not in d or "claimed" not in arr:
        return {**fail, "reason": "the certificate carries no excursion fixed point"}
    if abs(problem.dbar - d.get("dbar", -1)) > 0 or problem.horizon != d.get("horizon_s"):
        return {**fail, "reason": "the certificate is for another dbar or horizon"}
    loop = problem.loop
    err = mismatch(loop)
    if not err <= MISMATCH_TOL:
        return {**fail, "reason": f"model differs from the loop's rhs by {err:.3g} (relative)"}
    model = build_model(loop, Fraction(d["c"]))
    if isinstance(model, str):
        return {**fail, "reason": model}
    if list(model.active) != list(d["active"]):
        return {**fail, "reason": "the certificate's active regressors differ from the loop's"}
    PL, alpha = arr["P_L"], Fraction(d["alpha"])
    from workbench.worstcase.certify_adaptive_model import qarray

    lyap = check_lyapunov([model.A, qarray(model.Af)], PL, float(alpha))
    if isinstance(lyap, str):
        return {**fail, "reason": lyap}
    rates: dict[tuple[str, int], Rates] = {}
    for nm in model.phi_names():
        for sign in (1, -1):
            key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
            P, lam, nu = arr[f"P_{key}"], arr[f"lam_{key}"], arr[f"nu_{key}"]
            if not check_rate(model, nm, sign, P, lam, nu, PL, problem.horizon):
                return {**fail, "reason": f"dissipation inequality for {key} fails the exact check"}
            rates[(nm, sign)] = Rates(P, lam, nu)
    old = ctx.prec
    ctx.prec = PRECISION
    try:
        table = _l1_validated(model, problem.horizon)
        if isinstance(table, str):
            return {**fail, "reason": table}
        corr, xco = _rounding(model, PL, alpha, problem.horizon, lyap["mu"], lyap["Lam"])
        table = {nm: [row[k] + corr[nm][k] for k in range(3)] for nm, row in table.items()}
        s = Search(model, table, PL, float(alpha), xco, rates)  # type: ignore[arg-type]
        claimed = [arb(float(v)) for v in arr["claimed"]]
        new, info = _step(s, claimed, arb(problem.dbar), arb(problem.horizon), ball=True)
        below = all(n < c for n, c in zip(new, claimed, strict=True))
        if not below:
            return {
                **fail,
                "reason": "the claimed excursion bounds are not a strict post-fixed point",
            }
        from workbench.worstcase.validated import float_up

        delta = [0.0] * len(model.theta0)
        for j, i in enumerate(model.active):
            delta[i] = float_up(info["delta"][j])
        peak = float_up(info["Y"])
        bound = _objective_bound(problem, peak, info["delta"], model)
    finally:
        ctx.prec = old
    return {
        "ok": True,
        "reason": None,
        "peak": peak,
        "delta": delta,
        "bound": bound,
        "wall_s": time.perf_counter() - t0,
    }


def _objective_bound(
    problem: WorstCaseProblem, peak: Any, delta: list[Any], model: AdaptiveModel
) -> float | None:
    """The bound on the problem's objective from the peak and the excursion bounds."""
    from workbench.worstcase.validated import float_up

    if problem.objective in ("peak", "final"):
        return float(peak) if isinstance(peak, float) else float_up(peak)
    if problem.objective == "energy":
        span = arb(problem.horizon) - arb(problem.window_start) + arb(problem.dt)
        return float_up(span * arb(peak) ** 2)
    full = [arb(0)] * len(model.theta0)
    for j, i in enumerate(model.active):
        full[i] = delta[j]
    ref = problem.theta_star
    if ref is None:
        return None
    total = arb(0)
    for i, di in enumerate(full):
        offset = abs(arb(float(model.theta0[i])) - arb(float(ref[i])))
        total += (offset + di) ** 2
    return float_up(total.sqrt())


# ------------------------------------------------------------------ the public entry


def _candidate(
    problem: WorstCaseProblem, s: Search, scan: list[dict[str, Any]], wall: float
) -> BoundCertificate:
    """The float search's unproven candidate (``certified`` false), the re-check's input."""
    m = s.model
    assert s.claimed is not None
    arrays: dict[str, np.ndarray] = {
        "claimed": np.asarray(s.claimed, float),
        "P_L": s.PL,
        "A_float": m.Af,
        "B_float": m.Bf,
    }
    for (nm, sign), r in s.rates.items():
        key = f"{nm}_{'plus' if sign > 0 else 'minus'}"
        arrays[f"P_{key}"] = r.P
        arrays[f"lam_{key}"] = np.asarray(r.lam, float)
        arrays[f"nu_{key}"] = np.asarray(r.nu, float)
    for nm, row in s.table.items():
        arrays[f"l1_float_{nm}"] = np.asarray(row, float)
    details = {
        "c": str(m.c),
        "k": float(m.k),
        "alpha": str(Fraction(s.alpha)),
        "active": list(m.active),
        "states": list(m.states),
        "dbar": problem.dbar,
        "horizon_s": problem.horizon,
        "fixed_point": s.values,
        "scan": scan,
        "argument": (
            "theta~ = theta - theta(0), psi = theta~' phi; zeta = z - B_v psi obeys a linear "
            "system in (d, psi, r); |y|, |s|, |phi_i| <= l1 norms times (dbar, Psi, rho(S)); "
            "+-int_0^t y phi_i <= t sum_k lam_k U_k^2 + nu X_P^2 (exact-checked dissipation "
            "LMIs); a strict post-fixed point of (delta, S, Psi) -> (delta', S', Psi') closes "
            "the bootstrap on [0, T]"
        ),
        "search_wall_s": wall,
    }
    return BoundCertificate(
        bound=float(s.values["Y"]),
        certified=False,
        method=METHOD,
        assumptions=ASSUMPTIONS,
        arrays=arrays,
        details=details,
    )


def adaptive_bound(
    problem: WorstCaseProblem, *, c_grid: tuple[float, ...] = C_GRID
) -> BoundCertificate:
    """Certified upper bound on the objective of an ``mrac``/``mrac_smc`` worst-case problem.

    ``peak`` and ``final`` get :math:`\\sup_{t \\le T}|y|`; ``drift`` a bound on
    :math:`\\|\\theta(T) - \\theta_{ref}\\|_2` (reference ``theta*`` or ``theta(0)``, as the
    problem says); ``energy`` the window length times the squared peak bound. The float search
    scans the loop-transformation coefficient ``c`` (``mrac_smc`` only), keeps the tightest
    value and returns it only after :func:`recheck_adaptive` has validated it
    (``certified: true``); otherwise ``bound`` is None with the reason.
    """
    t0 = time.perf_counter()
    if problem.controller not in ("mrac", "mrac_smc"):
        return BoundCertificate.none(METHOD, f"not an adaptive loop: {problem.controller}")
    smc = bool(problem.loop.setup["controller"]["smc"]["enabled"])
    smc = smc and float(problem.loop.setup["controller"]["smc"]["eta"]) > 0
    grid = c_grid if smc else (0.0,)
    best: Search | None = None
    reasons: list[str] = []
    scan: list[dict[str, Any]] = []
    for c in grid:  # a quick scan with the affine storage
        got = search_c(problem.loop, c, problem.dbar, problem.horizon)
        if isinstance(got, str):
            reasons.append(f"c = {c}: {got}")
            scan.append({"c": c, "segments": 1, "peak": None, "reason": got})
            continue
        if got.claimed is None:
            reasons.append(f"c = {c}: {got.reason}")
            scan.append({"c": c, "segments": 1, "peak": None, "reason": got.reason})
            continue
        scan.append({"c": c, "segments": 1, "peak": got.values["Y"], "reason": None})
        if best is None or got.values["Y"] < best.values["Y"]:
            best = got
    # refine the best c (or, if none closed, the last ones of the grid) with a storage
    # piecewise affine on SEGMENTS pieces
    if all(r["reason"] and HOPELESS in r["reason"] for r in scan):
        refine: list[float] = []
        guesses: tuple[float, ...] = ()
    elif best is not None:
        refine = [float(best.model.c)]
        guesses = (best.values["Psi"] / problem.dbar,)
    else:
        refine, guesses = [grid[-1]], PSI_GUESSES[:1]
    for c in refine:
        got = search_c(
            problem.loop,
            c,
            problem.dbar,
            problem.horizon,
            segments=SEGMENTS,
            guesses=guesses,
            rounds=1,
        )
        if isinstance(got, str) or got.claimed is None:
            why = got if isinstance(got, str) else got.reason
            reasons.append(f"c = {c}, {SEGMENTS} storage pieces: {why}")
            scan.append({"c": c, "segments": SEGMENTS, "peak": None, "reason": why})
            continue
        scan.append({"c": c, "segments": SEGMENTS, "peak": got.values["Y"], "reason": None})
        if best is None or got.values["Y"] < best.values["Y"]:
            best = got
    wall = time.perf_counter() - t0
    if best is None:
        return BoundCertificate.none(METHOD, "; ".join(reasons) or "no candidate")
    cert = _candidate(problem, best, scan, wall)
    check = recheck_adaptive(problem, cert)
    cand = {
        f"{METHOD} (float)": float(best.values["Y"])
        if problem.objective in ("peak", "final")
        else None
    }
    if not check["ok"] or check["bound"] is None:
        return BoundCertificate.none(
            METHOD, f"validated re-check failed: {check['reason']}", candidates=cand
        )
    cand[METHOD] = check["bound"]
    details = {
        **cert.details,
        "recheck": {k: v for k, v in check.items() if k != "ok"},
        "delta_bound": check["delta"],
        "peak_bound": check["peak"],
    }
    return BoundCertificate(
        bound=check["bound"],
        certified=True,
        method=METHOD,
        assumptions=ASSUMPTIONS,
        candidates=cand,
        arrays=cert.arrays,
        details=details,
    )
