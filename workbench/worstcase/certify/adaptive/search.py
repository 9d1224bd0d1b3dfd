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

The search (floats) scans ``c`` with an affine-in-t storage (each ``c``'s claim:
:func:`~workbench.worstcase.certify.adaptive.claim.search_c`), refines the best ``c`` with
:data:`~workbench.worstcase.certify.adaptive.dissipation.SEGMENTS` pieces, and hands its candidate
to the independent validated re-check (:mod:`workbench.worstcase.certify.adaptive.recheck`,
exact-rational matrix inequalities, ball-arithmetic l1 norms and map). Only then is ``certified``
true. The map itself is in :mod:`workbench.worstcase.certify.adaptive.excursion`.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive import attempts
from workbench.worstcase.certify.adaptive.c_scan import below_grid, parabola_vertex
from workbench.worstcase.certify.adaptive.claim import PSI_GUESSES, search_c
from workbench.worstcase.certify.adaptive.dissipation import SEGMENTS
from workbench.worstcase.certify.adaptive.excursion import Rates, Search, weights
from workbench.worstcase.certify.adaptive.model import PlantPerturbation
from workbench.worstcase.certify.adaptive.recheck import certified, recheck_adaptive
from workbench.worstcase.certify.certificate import BoundCertificate, Failed
from workbench.worstcase.problem import WorstCaseProblem

__all__ = ["adaptive_bound", "recheck_adaptive", "unproven_candidate"]

METHOD = "excursion_fixed_point"
C_GRID = (0.5, 0.8, 0.9, 1.0)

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
