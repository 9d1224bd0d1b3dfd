"""One claim of the windowed search (:mod:`~workbench.worstcase.certify.adaptive.windowed.search`
chooses which): at one loop-transformation factor ``c``, window count and centre, the
multipliers and dissipation storages solved in rounds, then a strict post-fixed point of the
windowed map (:mod:`~workbench.worstcase.certify.adaptive.windowed.argument`), in floats.
Nothing here is proven; the re-check
(:func:`~workbench.worstcase.certify.adaptive.windowed.recheck.recheck_windowed`) proves a
claim or refuses it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive.dissipation import lyapunov_weight
from workbench.worstcase.certify.adaptive.excursion import Rates, rho_of
from workbench.worstcase.certify.adaptive.rate_solver import RateSolver
from workbench.worstcase.certify.adaptive.windowed.argument import (
    Windowed,
    WindowFailed,
    inside,
    windowed_map,
)
from workbench.worstcase.certify.adaptive.windowed.constraint import forms, propose
from workbench.worstcase.certify.adaptive.windowed.floor import dominated, model_and_chunks
from workbench.worstcase.certify.certificate import (
    DIVERGES,
    DOMINATED,
    NOT_CONVERGED,
    SOLVER_FAILED,
    UNSTABLE,
    Failed,
)
from workbench.worstcase.problem import WorstCaseProblem

__all__ = [
    "CONSTRAINED_ROUNDS",
    "INFLATE",
    "KEEP",
    "MAX_ITER",
    "ROUNDS",
    "STOP_GAIN",
    "Claim",
    "claim_at",
    "constrained",
]

#: The claimed point: the fixed point, iterated with this relative inflation until it settles.
INFLATE = 1e-4
#: Iterations of the float map allowed to reach its fixed point, and to settle the inflated one.
MAX_ITER = 400
#: Rounds of multipliers re-solved at the last fixed point's weights (:func:`claim_at`). A
#: fixed point that diverges in the first round ends the search at that ``c``: retrying at a ten
#: and a hundred times larger psi weight (as the search did before) never closed one, measured
#: on every windowed search of the 64 designs of ``certified_coverage`` (44 that diverged, each
#: in all three rounds) and of the paper study's adaptive loops at dbar 1, 1.5, 2 and 3, and
#: cost 20 % of the coverage's certificate time.
ROUNDS = 3
#: A round is kept only when it tightens the float peak by more than KEEP (relative).
KEEP = 1e-4
#: After a round that tightened by less than STOP_GAIN no further round is solved. Measured (the
#: paper study's adaptive loops at dbar 1 and 2, and 16 designs of ``certified_coverage``): a
#: round after one that gained g gained at most 0.07 g, so after g < 7e-4 (twice that margin)
#: it gains less than KEEP and would be discarded; its six LMI solves are saved. (2e-3 was
#: measured too large: one design's third round gained 1.3e-4 after 1.8e-3.)
STOP_GAIN = 7e-4


def _decay(alpha: float, h: float, windows: int) -> list[float]:
    """``int`` of ``e^{-alpha t}`` over each window ``[j h, (j + 1) h]``, in floats."""
    return [
        (math.exp(-alpha * j * h) - math.exp(-alpha * (j + 1) * h)) / alpha for j in range(windows)
    ]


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
    w: Windowed, solver: RateSolver, U: np.ndarray, X: float, forms: np.ndarray | None = None
) -> dict[tuple[str, int], Rates] | Failed:
    pairs = [(nm, sign) for nm in w.model.phi_names() for sign in (1, -1)]
    answers = solver.solve_many([(nm, sign, False) for nm, sign in pairs], U, X, forms)
    rates = {}
    for (nm, sign), (got, violated) in zip(pairs, answers, strict=True):
        if got is None:
            why = ""
            if violated is not None:
                why = (
                    f" (the solver's answer violates it by {violated:.1e} relative "
                    "in floats: the exact check would refuse it)"
                )
            return Failed(
                SOLVER_FAILED,
                f"dissipation LMI for {'+' if sign > 0 else '-'}int "
                f"y {nm} on {w.windows} pieces not solved{why}",
            )
        rates[(nm, sign)] = Rates(*got)
    return rates


def _weights(model: Any, dbar: float, row: Any) -> np.ndarray:
    """The storage LMIs' input weights ``(d, psi, r)`` from a claim's row ``(delta..., S, Psi)``
    (its last window's, the envelope): ``dbar``, ``Psi`` and the remainder's bound at ``S``."""
    na = len(model.active)
    return np.array([dbar, row[na + 1], float(rho_of(model, float(row[na]), ball=False))])


def _scales(model: Any, alpha: float, T: float) -> tuple[float, float]:
    r"""What the searches of one model share: the scale of theta, ``1 + max |theta(0)|`` (an
    excursion above ten times it counts as diverging, :func:`_iterate`), and the state bound's
    factor :math:`(1 - e^{-\alpha T})/\alpha`."""
    return 1.0 + float(np.max(np.abs(model.theta0))), (1 - math.exp(-alpha * T)) / alpha


Claim = tuple[Windowed, list[list[float]], dict[str, Any], np.ndarray, float]


def claim_at(
    problem: WorstCaseProblem,
    c: float,
    windows: int,
    centre: np.ndarray | None = None,
    above: float | None = None,
    seed: list[list[float]] | None = None,
    plain: bool = True,
) -> Claim | Failed:
    """Model, multipliers and a strict post-fixed point of the windowed map for one ``c``
    (with the loop frozen at *centre* instead of ``theta(0)`` when given). With *above*, a
    search whose floor (:mod:`~workbench.worstcase.certify.adaptive.windowed.floor`) is above
    it is not run: ``Failed(DOMINATED)``. Where the plain multipliers' fixed point diverges and
    a *seed* claim is given (rows ``(delta..., S, Psi)`` per window, e.g. a smaller dbar's claim
    scaled up), the multipliers constrained by the seed's psi (:func:`constrained`) are tried
    from it; with a *seed* and not *plain*, only those (where the plain ones are known to
    diverge: the continuation's steps after one that needed the constraint)."""
    dbar, T = float(problem.dbar), float(problem.horizon)
    built = model_and_chunks(problem, c, windows, centre)
    if isinstance(built, Failed):
        return built
    model, chunks = built
    why_not = dominated(model, chunks, dbar, above)
    if why_not is not None:
        return Failed(DOMINATED, why_not)
    PL, alpha = lyapunov_weight(model.Af)
    if not alpha > 0:
        return Failed(UNSTABLE, "the frozen loop has no decay rate alpha > 0")
    bnorm = [math.sqrt(max(0.0, float(b @ PL @ b))) for b in model.Bf.T]
    w = Windowed(
        model=model,
        windows=windows,
        horizon=T,
        chunks=chunks,
        bnorm=bnorm,
        decay=_decay(alpha, T / windows, windows),
        rates={},
        offset=None if centre is None else [float(v) for v in model.centre_offset],
    )
    if seed is not None and not plain:
        return constrained(problem, (w, seed, {}, PL, alpha), grow=SEED_GROWTHS)
    solver = RateSolver(model, PL, horizon=T, segments=windows)
    scale, tau = _scales(model, alpha, T)
    best: tuple[dict, list[list[float]], float] | None = None
    why: Failed | None = None
    U = np.array([dbar, 1e-2 * dbar, 0.0])
    for _round in range(ROUNDS):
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
            why = got  # no retry at a larger psi weight: see ROUNDS
            break
        _, info = windowed_map(w, got, dbar, ball=False)
        Y = max(info["Y"])
        if best is not None and Y >= best[2] * (1 - KEEP):
            break
        gained = None if best is None else 1 - Y / best[2]
        best = (rates, got, Y)
        if gained is not None and gained < STOP_GAIN:
            break  # the next round would gain less than KEEP (measured: see STOP_GAIN)
        U = _weights(model, dbar, got[-1])  # the fixed point is non-decreasing
    if best is None:
        failed = why or Failed(DIVERGES, "windowed fixed point does not close")
        if seed is None or failed.status == SOLVER_FAILED:
            return failed
        seeded = constrained(problem, (w, seed, {}, PL, alpha), grow=SEED_GROWTHS)
        if not isinstance(seeded, Failed):
            return seeded
        return replace(failed, reason=f"{failed.reason}; from the seed: {seeded.reason}")
    w.rates = best[0]
    return _settled(w, best[1], dbar, PL, alpha)


def _settled(
    w: Windowed, claimed: list[list[float]], dbar: float, PL: np.ndarray, alpha: float
) -> Claim | Failed:
    """The claim: the fixed point *claimed* of *w*'s map, iterated with the relative inflation
    :data:`INFLATE` until it settles, if that is a strict post-fixed point."""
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


#: Rounds of the constrained multipliers (:func:`constrained`), each seeded by the last fixed
#: point, while the float peak tightens by more than KEEP.
CONSTRAINED_ROUNDS = 3
#: A seed whose constrained fixed point diverges is a guess that was too small: it is grown by
#: SEED_GROWTH and tried again, at most SEED_GROWTHS times (only for a seed from outside the
#: search, :func:`claim_at`'s); a fixed point outside the excursion its seed assumed is the next
#: seed, within the same number of solves.
SEED_GROWTH = 1.3
SEED_GROWTHS = 2


def constrained(problem: WorstCaseProblem, got: Claim, grow: int = 0) -> Claim | Failed:
    """A claim with multipliers constrained by psi's bound
    (:mod:`~workbench.worstcase.certify.adaptive.windowed.constraint`), seeded by the claim of
    *got* ``(w, claim, info, PL, alpha)`` on the same model and chunks: the constraint proposed
    from the seed, the storage LMIs solved with it, and the least fixed point of the map with
    those multipliers; a fixed point inside the excursion the constraint assumes is a claim,
    and every fixed point seeds the next solve (up to :data:`CONSTRAINED_ROUNDS` solves, and
    *grow* more where a seed was too small, see :data:`SEED_GROWTH`, while the claim tightens).
    Returns the tightest claim (a new :class:`Windowed` carrying the constraint, settled with the
    map that gives no bound outside it), or why none closed. Nothing here is proven."""
    base, seed, _info, PL, alpha = got
    model, dbar, T = base.model, float(problem.dbar), float(problem.horizon)
    na = len(model.active)
    solver = RateSolver(model, PL, horizon=T, segments=base.windows)
    scale, tau = _scales(model, alpha, T)
    best: tuple[Windowed, list[list[float]], float] | None = None
    why: Failed = Failed(DIVERGES, "the constrained windowed fixed point does not close")
    for _solve in range(CONSTRAINED_ROUNDS + grow):
        cons = propose(base, seed, dbar)
        w = replace(base, rates={}, constraint=cons)
        U = _weights(model, dbar, np.maximum.accumulate(np.asarray(seed, float), axis=0)[-1])
        X = tau * float(np.dot(base.bnorm, U))
        rates = _solve_rates(w, solver, U, X, forms(model, cons, exact=False))
        if isinstance(rates, Failed):
            why = rates
            break
        w.rates = rates
        # where the fixed point lies, the assumed excursion not enforced: a fixed point
        # outside it is the next seed (the claim must lie inside, which _settled enforces)
        fixed = _iterate(replace(w, constraint=None), dbar, scale)
        if isinstance(fixed, Failed):
            why = Failed(fixed.status, f"with psi constrained: {fixed.reason}")
            if best is None and grow > 0:  # a seed too small: grown, once per growth allowed
                grow -= 1
                seed = [[v * SEED_GROWTH for v in row] for row in seed]
                continue
            break
        if inside(cons.assumed, np.maximum.accumulate(np.asarray(fixed, float), axis=0), na):
            Y = max(windowed_map(w, fixed, dbar, ball=False)[1]["Y"])
            if best is not None and Y >= best[2] * (1 - KEEP):
                break
            best = (w, fixed, Y)
        else:
            why = Failed(DIVERGES, "with psi constrained: the fixed point leaves the excursion "
                         "it assumes")  # fmt: skip
        seed = fixed
    if best is None:
        return why
    return _settled(best[0], best[1], dbar, PL, alpha)
