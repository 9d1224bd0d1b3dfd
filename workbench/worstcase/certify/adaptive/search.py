r"""Certified finite-horizon worst-case bounds for the adaptive loops ``mrac`` and ``mrac_smc``.

The argument (``method = "excursion_fixed_point"``)
----------------------------------------------------
With :math:`\tilde\theta = \theta - \theta(0)` and :math:`\psi = \tilde\theta^T\varphi`, the loop is
*exactly* the linear system :math:`\dot\zeta = A\zeta + B_d d + B_\psi\psi + B_r r`
(:mod:`workbench.worstcase.certify.adaptive.model`: the frozen loop at :math:`\theta(0)`, eq 24's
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
dissipation certificates of :mod:`workbench.worstcase.certify.adaptive.dissipation` give
:math:`|\tilde\theta_i(t)| \le \delta_i' = \Gamma_i\max_{\pm, j}
[\sum_k U_k^2\int_0^{t_j}\lambda^\pm_{i,k} + \nu^\pm_{i,j} X_P^2]` over the nodes
:math:`t_j` of a storage piecewise affine in t (this keeps the sign cancellations of
:math:`y\varphi_i` that the naive :math:`\Gamma_i T\sup|\varphi_i|\sup|y|` throws away). If the
claimed :math:`(\delta, S, \Psi)` satisfies :math:`\delta' < \delta`, :math:`S' < S`,
:math:`\Psi' < \Psi` strictly, the assumed bounds can never be reached first (all signals are
continuous and start at 0, and each derived bound on :math:`[0, t]` only uses the input on
:math:`[0, t]`), so they hold on all of :math:`[0, T]` for every measurable
:math:`|d(t)| \le \bar d`, the solution exists there, and :math:`\sup_{t \le T}|y| \le Y`,
:math:`|\theta_i(t) - \theta_i(0)| \le \delta_i'`. The claimed point is found by iterating the
(monotone) map from zero to its least fixed point and inflating it slightly; ``c`` is scanned.

The search (floats) scans ``c`` with an affine-in-t storage, refines the best ``c`` with
:data:`~workbench.worstcase.certify.adaptive.dissipation.SEGMENTS` pieces, and hands its candidate
to the independent validated re-check (:mod:`workbench.worstcase.certify.adaptive.recheck`,
exact-rational matrix inequalities, ball-arithmetic l1 norms and map). Only then is ``certified``
true. The map itself is in :mod:`workbench.worstcase.certify.adaptive.excursion`.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive import attempts
from workbench.worstcase.certify.adaptive.c_scan import below_grid, parabola_vertex
from workbench.worstcase.certify.adaptive.dissipation import (
    SEGMENTS,
    RateSolver,
    lyapunov_weight,
    node_values,
    state_coefficients,
)
from workbench.worstcase.certify.adaptive.excursion import (
    MAX_ITER,
    Rates,
    Search,
    excursion_step,
    fixed_point,
    rho_of,
    weights,
)
from workbench.worstcase.certify.adaptive.model import AdaptiveModel, PlantPerturbation, build_model
from workbench.worstcase.certify.adaptive.recheck import certified, recheck_adaptive
from workbench.worstcase.certify.certificate import (
    HOPELESS,
    SOLVER_FAILED,
    UNSTABLE,
    BoundCertificate,
    Failed,
)
from workbench.worstcase.linear.bounds import exp_integral, power_rows
from workbench.worstcase.problem import WorstCaseProblem

__all__ = ["adaptive_bound", "recheck_adaptive", "search_c", "unproven_candidate"]

METHOD = "excursion_fixed_point"
C_GRID = (0.5, 0.8, 0.9, 1.0)
PSI_GUESSES = (1e-2, 1e-1, 1e-3)
INFLATE = 1e-4
#: A re-solve of the multipliers is kept only when it tightens the float peak by more than KEEP
#: (relative).
KEEP = 1e-4
#: After a re-solve that tightened by less than STOP_GAIN no further one is tried: the rule and
#: the value of :data:`~workbench.worstcase.certify.adaptive.windowed.search.STOP_GAIN` (here a
#: re-solve after one that gained g gained at most 0.003 g on the paper study).
STOP_GAIN = 7e-4

ASSUMPTIONS = (
    "d measurable with |d(t)| <= dbar on [0, T]; r = 0; the loop starts at rest with "
    "theta(0) = mrac.theta0",
    "the loop equals the exact rational model rebuilt from its setup (proven: its CasADi "
    "graph replayed as an exact polynomial, the tanh compensator matched node for node)",
    "theta - theta(0) is bounded by a strict post-fixed point of the excursion map (bootstrap "
    "over [0, T]); y, s, phi bounded by l1 norms of the transformed linear loop",
    "the adaptation integrals int y phi_i bounded by dissipation inequalities with a "
    "sign-indefinite storage piecewise affine in t, checked in exact rational arithmetic",
    "l1 norms validated in ball arithmetic (python-flint arb), plus a proven bound for the "
    "rounding of the model to floats",
)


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
    ad, _ = exp_integral(model.Af, step)
    out: dict[str, np.ndarray] = {name: np.zeros(model.m) for name in model.outputs_f}
    for k in range(model.m):
        b = model.Bf[:, k]
        states = power_rows(ad, b, count + 1) if np.any(b != 0) else None
        for name, (C, D) in model.outputs_f.items():
            if states is None:
                out[name][k] = abs(float(D[k]))
                continue
            h = np.abs(states @ C)
            out[name][k] = step * (h.sum() - 0.5 * (h[0] + h[-1])) + abs(float(D[k]))
    return out


def embedded(r: Rates, segments: int) -> Rates:
    """Multipliers of the affine storage (one segment) written on *segments* pieces.

    The same storage: the nodes' :math:`P_j` and :math:`\\nu_j` interpolate the two ends, the
    rate multipliers stay constant. Each piece's matrix inequality is then a convex combination
    of the one-piece inequalities at its two ends, and the node values of the bound lie on the
    one-piece bound, so its largest value is the same (up to rounding, which the exact re-check
    decides like any other proposal).
    """
    t = np.arange(segments + 1) / segments
    P0, P1 = r.P[0], r.P[-1]
    return Rates(
        P=np.array([P0 + tj * (P1 - P0) for tj in t]),
        lam=np.repeat(np.asarray(r.lam)[:1], segments, axis=0),
        nu=r.nu[0] + t * (r.nu[-1] - r.nu[0]),
    )


def _solve_rates(
    s: Search,
    solver: RateSolver,
    U: np.ndarray,
    prior: dict[tuple[str, int], Rates] | None = None,
    quick: bool = False,
) -> Failed | None:
    """Multipliers for every regressor and sign at the weights *U* (into ``s.rates``).

    Where *prior* (multipliers of the same model and storage length) gives a smaller bound at
    *U* than the solver's answer, *prior*'s is kept: the solver's optimum is not always found
    (these LMIs are badly conditioned), and a proposal that is worse than a known feasible point
    only costs closing. *quick*: one solver attempt even without a prior.
    """
    X = float(s.xcoef @ U)
    rates: dict[tuple[str, int], Rates] = {}

    def value(r: Rates) -> float:
        return max(node_values(r.lam, r.nu, np.asarray(U, float) ** 2, X**2, solver.horizon))

    pairs = [(nm, sign) for nm in s.model.phi_names() for sign in (1, -1)]
    priors = [None if prior is None else prior.get(pair) for pair in pairs]
    requests = [
        (nm, sign, quick or old is not None) for (nm, sign), old in zip(pairs, priors, strict=True)
    ]
    answers = solver.solve_many(requests, U, X)
    for (nm, sign), old, (got, _) in zip(pairs, priors, answers, strict=True):
        if got is None and old is None:
            return Failed(
                SOLVER_FAILED,
                f"dissipation LMI for {'+' if sign > 0 else '-'}int y {nm} not solved",
            )
        new = None if got is None else Rates(*got)
        if new is None or (old is not None and value(old) < value(new)):
            new = old
        assert new is not None
        rates[(nm, sign)] = new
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
    perturbation: PlantPerturbation | None = None,
    start: tuple[float, ...] | None = None,
    prior: dict[tuple[str, int], Rates] | None = None,
    fallback: bool = True,
    quick: bool = False,
) -> Search | Failed:
    """Model, multipliers and a strict post-fixed point for one loop-transformation ``c``.

    *segments* is the number of pieces of the time-varying storage (1: affine in t); the
    first multipliers are solved at the weights ``Psi = guess * dbar`` for the first of
    *guesses* (then, with *fallback*, of :data:`PSI_GUESSES`; each value is tried once) whose
    fixed point closes, then re-solved at most *rounds* times at the weights of the fixed point
    found. *start*, the weights ``(dbar, Psi, rho[, W])`` at another search's fixed point (the
    affine storage's), is tried before every guess; *prior*, that search's multipliers (in their
    :func:`embedded` form), is kept wherever it bounds better than the solver's answer;
    *quick* makes one solver attempt per LMI (no fallback solver).
    *perturbation* covers every plant of a box around the loop's plant
    (:class:`~workbench.worstcase.certify.adaptive.model.PlantPerturbation`).
    """
    model = build_model(loop, Fraction(c).limit_denominator(1000), perturbation)
    if isinstance(model, Failed):
        return model
    if not np.all(np.linalg.eigvals(model.Af).real < 0):
        return Failed(UNSTABLE, f"the transformed frozen loop is unstable at c = {c}")
    PL, alpha = lyapunov_weight(model.Af)
    s = Search(
        model=model,
        table=l1_float(model, horizon),
        PL=PL,
        alpha=alpha,
        xcoef=state_coefficients(model.Bf, PL, alpha, horizon),
        rates={},
    )
    rho0 = rho_of(model, float(s.table["s"][0]) * dbar, ball=False) if model.smc else 0.0
    solver = RateSolver(model, PL, horizon=horizon, segments=segments)
    best: tuple[np.ndarray, dict] | None = None
    best_rates: dict[tuple[str, int], Rates] = {}
    kept = None
    if prior is not None:
        kept = {k: r if len(r.lam) == segments else embedded(r, segments) for k, r in prior.items()}
    firsts: list[np.ndarray] = []  # first weights for the multipliers
    if start is not None and len(start) == model.m:
        firsts.append(np.asarray(start, float))
    for guess in dict.fromkeys((*guesses, *(PSI_GUESSES if fallback else ()))):
        guessed = [dbar, guess * dbar, rho0]  # from a guess of Psi / dbar
        if perturbation is not None:  # a first guess of |w|: the disturbance's own share
            guessed.append(float(perturbation.input_gain) * dbar * (1 + guess))
        firsts.append(np.array(guessed))
    for U0 in firsts:
        why = _solve_rates(s, solver, U0, kept, quick)
        if why is not None:
            s.reason = why.reason
            return s
        got = fixed_point(s, dbar, horizon)
        if isinstance(got, Failed):
            s.reason = got.reason
            if got.status == HOPELESS:  # the disturbance alone already moves theta too far
                s.hopeless = True
                return s
            continue
        best, best_rates = got, s.rates
        break
    if best is None:
        return s
    if kept is not None and all(best_rates[k] is kept.get(k) for k in best_rates):
        rounds = 0  # the solver improved on none of the prior multipliers: re-solving won't
    for _round in range(rounds):  # re-solve the multipliers at the fixed point's weights
        x = best[0]
        why = _solve_rates(
            s, solver, np.array(weights(model, x, dbar, ball=False), float), kept, quick
        )
        again = None if why is not None else fixed_point(s, dbar, horizon)
        if again is None or isinstance(again, Failed) or again[1]["Y"] >= best[1]["Y"] * (1 - KEEP):
            break
        gained = 1 - again[1]["Y"] / best[1]["Y"]
        best, best_rates = again, s.rates
        if gained < STOP_GAIN:
            break  # the next round would gain less than KEEP (measured: see STOP_GAIN)
    s.rates, s.reason = best_rates, None
    x, info = best
    # a strict post-fixed point: the least fixed point of (1 + INFLATE) F + tiny, from x
    claimed = x
    for _ in range(MAX_ITER):
        image, _ = excursion_step(s, claimed, dbar, horizon, ball=False)
        nxt = (1 + INFLATE) * np.asarray(image, float) + 1e-30 * (1.0 + dbar)
        if np.all(np.abs(nxt - claimed) <= 1e-12 * np.abs(nxt)):
            claimed = nxt
            break
        claimed = nxt
    new, info = excursion_step(s, claimed, dbar, horizon, ball=False)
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


# ------------------------------------------------------------------ the public entry


def unproven_candidate(
    problem: WorstCaseProblem, s: Search, scan: list[dict[str, Any]], wall: float
) -> BoundCertificate:
    """The float search's unproven candidate (``certified`` false), the re-check's input
    (also built by the box cover's warm searches, :mod:`workbench.worstcase.certify.box.subbox`)."""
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
        "inputs": list(m.inputs),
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


def float_search(
    problem: WorstCaseProblem,
    *,
    c_grid: tuple[float, ...] = C_GRID,
    perturbation: PlantPerturbation | None = None,
    pieces: bool = True,
) -> tuple[list[Search], list[dict[str, Any]], list[str]]:
    """The float search of :func:`adaptive_bound`: ``(found, scan, reasons)``, no proof.

    A quick scan of ``c`` (``mrac_smc`` only) with the affine storage, plus the ``c`` that
    :mod:`~workbench.worstcase.certify.adaptive.c_scan` proposes (the vertex of a parabola
    through the best points; below the grid where none of it closes); then the best ``c`` (or,
    if none closed, the last of the grid, at one guess of Psi) with the storage piecewise affine on
    :data:`SEGMENTS` pieces, its multipliers first solved at the weights of the affine storage's
    fixed point: weights tuned to a guess overfit the piecewise storage to that guess, and its
    fixed point then diverges where the affine one closes. Without *pieces* the affine storage
    alone. ``found`` holds every search that closed, smallest claimed peak first.
    """
    smc = bool(problem.loop.setup["controller"]["smc"]["enabled"])
    smc = smc and float(problem.loop.setup["controller"]["smc"]["eta"]) > 0
    grid = c_grid if smc else (0.0,)
    best: Search | None = None
    found: list[Search] = []
    reasons: list[str] = []
    scan: list[dict[str, Any]] = []
    hopeless: list[bool] = []  # per scan entry: the disturbance alone moves theta too far

    def affine(c: float) -> bool:  # one c of the quick scan with the affine storage
        nonlocal best
        got = search_c(problem.loop, c, problem.dbar, problem.horizon, perturbation=perturbation)
        hopeless.append(not isinstance(got, Failed) and got.claimed is None and got.hopeless)
        if isinstance(got, Failed) or got.claimed is None:
            reasons.append(f"c = {c}: {got.reason}")
            scan.append({"c": c, "segments": 1, "peak": None, "reason": got.reason})
            return False
        scan.append({"c": c, "segments": 1, "peak": got.values["Y"], "reason": None})
        found.append(got)
        if best is None or got.values["Y"] < best.values["Y"]:
            best = got
        return True

    for c in grid:
        affine(c)
    vertex = parabola_vertex([(e["c"], e["peak"]) for e in scan if e["peak"] is not None])
    if vertex is not None:
        affine(vertex)
    if best is None and len(grid) > 1 and not all(hopeless):
        below_grid(affine, min(grid))
    start: tuple[float, ...] | None = None
    prior: dict[tuple[str, int], Rates] | None = None
    if not pieces or all(hopeless):
        refine: list[float] = []
        guesses: tuple[float, ...] = ()
    elif best is not None:
        assert best.claimed is not None
        refine = [float(best.model.c)]
        guesses = (best.values["Psi"] / problem.dbar,)
        start = tuple(float(v) for v in weights(best.model, best.claimed, problem.dbar, ball=False))
        prior = best.rates
    else:  # one try: the piecewise storage has not been seen to close where no affine one did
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
            perturbation=perturbation,
            start=start,
            prior=prior,
            fallback=best is not None,
            quick=best is None,
        )
        if isinstance(got, Failed) or got.claimed is None:
            why = got.reason
            reasons.append(f"c = {c}, {SEGMENTS} storage pieces: {why}")
            scan.append({"c": c, "segments": SEGMENTS, "peak": None, "reason": why})
            continue
        scan.append({"c": c, "segments": SEGMENTS, "peak": got.values["Y"], "reason": None})
        found.append(got)
    return sorted(found, key=lambda g: float(g.values["Y"])), scan, reasons


def _validated(
    problem: WorstCaseProblem,
    best: Search,
    scan: list[dict[str, Any]],
    wall: float,
    perturbation: PlantPerturbation | None,
) -> BoundCertificate:
    """The re-checked certificate of the float search's *best* (``certified`` false, with the
    reason, when the validated re-check fails)."""
    cert = unproven_candidate(problem, best, scan, wall)
    check = recheck_adaptive(problem, cert, perturbation=perturbation)
    cand = {
        f"{METHOD} (float)": float(best.values["Y"])
        if problem.objective in ("peak", "final")
        else None
    }
    if not check.ok or check.bound is None:
        return BoundCertificate.none(
            METHOD, f"validated re-check failed: {check.reason}", candidates=cand
        )
    cand[METHOD] = check.bound
    return certified(cert, check, method=METHOD, assumptions=ASSUMPTIONS, candidates=cand)


@attempts.remembering
def adaptive_bound(
    problem: WorstCaseProblem,
    *,
    c_grid: tuple[float, ...] = C_GRID,
    perturbation: PlantPerturbation | None = None,
    pieces: bool = True,
) -> BoundCertificate:
    """Certified upper bound on the objective of an ``mrac``/``mrac_smc`` worst-case problem.

    ``peak`` and ``final`` get :math:`\\sup_{t \\le T}|y|`; ``drift`` a bound on
    :math:`\\|\\theta(T) - \\theta_{ref}\\|_2` (reference ``theta*`` or ``theta(0)``, as the
    problem says); ``energy`` the window length times the squared peak bound. The float search
    (:func:`float_search`) proposes candidates, tightest first; the first (or, when its re-check
    fails, the second) is returned only after :func:`recheck_adaptive` has validated it
    (``certified: true``); otherwise ``bound`` is None with the reason. With *perturbation* the
    bound holds for every plant of the box it describes, not only the loop's own. *pieces*
    (default) lets the search try the piecewise storage after the affine one.
    """
    t0 = time.perf_counter()
    if problem.controller not in ("mrac", "mrac_smc"):
        return BoundCertificate.none(METHOD, f"not an adaptive loop: {problem.controller}")
    found, scan, reasons = float_search(
        problem, c_grid=c_grid, perturbation=perturbation, pieces=pieces
    )
    wall = time.perf_counter() - t0
    if not found:
        return BoundCertificate.none(METHOD, "; ".join(reasons) or "no candidate")
    cert = _validated(problem, found[0], scan, wall, perturbation)
    if not cert.certified and len(found) > 1:  # the runner-up may pass where the best did not
        again = _validated(problem, found[1], scan, wall, perturbation)
        cert = again if again.certified else cert
    return cert
