r"""The single fixed point's claim at one loop-transformation factor ``c``
(:func:`~workbench.worstcase.certify.adaptive.search.float_search` chooses which ``c``): the
transformed model, the multipliers of the dissipation storages solved at the weights of a guess
and re-solved at those of the fixed point found, and a strict post-fixed point of the excursion
map (:mod:`~workbench.worstcase.certify.adaptive.excursion`), in floats. The argument is written
in :mod:`~workbench.worstcase.certify.adaptive.search`; nothing here is proven: the validated
re-check (:mod:`~workbench.worstcase.certify.adaptive.recheck`) proves a claim or refuses it.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive.dissipation import (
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
from workbench.worstcase.certify.adaptive.rate_solver import RateSolver
from workbench.worstcase.certify.certificate import HOPELESS, SOLVER_FAILED, UNSTABLE, Failed
from workbench.worstcase.linear.bounds import exp_integral, power_rows

__all__ = ["INFLATE", "KEEP", "PSI_GUESSES", "STOP_GAIN", "embedded", "l1_float", "search_c"]

PSI_GUESSES = (1e-2, 1e-1, 1e-3)
INFLATE = 1e-4
#: A re-solve of the multipliers is kept only when it tightens the float peak by more than KEEP
#: (relative).
KEEP = 1e-4
#: After a re-solve that tightened by less than STOP_GAIN no further one is tried: the rule and
#: the value of :data:`~workbench.worstcase.certify.adaptive.windowed.claim.STOP_GAIN` (here a
#: re-solve after one that gained g gained at most 0.003 g on the paper study).
STOP_GAIN = 7e-4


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
