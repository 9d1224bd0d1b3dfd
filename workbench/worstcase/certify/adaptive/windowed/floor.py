r"""A floor under every peak the windowed search can give, from the chunk norms alone (no LMI).

The windowed map (:func:`~workbench.worstcase.certify.adaptive.windowed.argument.windowed_map`)
bounds each output by chunk sums over the input envelope :math:`U_j = (\bar d, \Psi_j,
\rho(S_j))`, with non-negative chunks and :math:`\rho` non-decreasing. Drop every term of the
adaptation (:math:`\Psi_j = 0`): what is left is the *restricted* map

.. math::

    S_k \mapsto \sum_{m \le k} c^{s,d}_m \bar d + c^{s,r}_m \rho(S_{k-m}), \qquad
    Y_k = \sum_{m \le k} c^{y,d}_m \bar d + c^{y,r}_m \rho(S_{k-m}),

which is below the full map at every point and monotone. Any claim the search can end with is
a post-fixed point :math:`x \ge F(x)` of the full map, so the iterates of the restricted map
from 0 stay below it (:math:`z \le x \Rightarrow F_r(z) \le F_r(x) \le F(x) \le x`), and the
claim's peak :math:`\max_k Y_k` is at least the floor :math:`\max_k Y_k(z)` at any iterate
*z*. The validated re-check only adds to these terms (chunks bounded from above, rounding
terms), so the floor is also below every bound the re-check can prove, up to the error of the
float chunks (a trapezoid rule with at least 4000 steps per window). Measured: the float peak
of a claim and its re-checked bound differ by at most 1.3e-7 relative (the paper study's mrac
at dbar 1, ``mrac_smc`` at dbar 1 and 2, and the tests' 2.5-s study), so :data:`MARGIN`
leaves a factor of thousands.

:func:`dominated` uses it to skip a search that cannot end below a bound already certified
(the single fixed point's): skipping it changes no bound, and saves its LMI solves (measured
on the paper study's ``mrac_smc`` at dbar 0.25 and 0.5, where the single fixed point is
tighter than every windowed claim: 12.5 and 20.5 s). Nothing here is proven, and nothing
proven depends on it: it only decides what is not searched.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive.excursion import rho_of
from workbench.worstcase.certify.adaptive.model import AdaptiveModel, build_model
from workbench.worstcase.certify.adaptive.windowed.argument import envelope_sum
from workbench.worstcase.certify.certificate import UNSTABLE, Failed
from workbench.worstcase.linear.bounds import exp_integral, power_rows
from workbench.worstcase.problem import WorstCaseProblem

__all__ = [
    "FLOOR_COARSE",
    "MARGIN",
    "chunks_float",
    "dominated",
    "lowest_floor",
    "model_and_chunks",
    "peak_floor",
]

#: A search is skipped only when its floor exceeds a bound proven by another method by this
#: much (relative): thousands of times the float chunks' error (see the module documentation).
MARGIN = 1e-3
_ITERATIONS = 60


def peak_floor(m: AdaptiveModel, chunks: dict[str, list[list[Any]]], dbar: float) -> float:
    """The floor under the peak of every claim the windowed search can give on model *m* with
    the float chunk norms *chunks* (output -> input -> window, as
    :func:`chunks_float` gives them):
    the restricted map iterated from 0."""
    W = len(chunks["y"][0])

    def envelope(S: list[float]) -> list[list[float]]:  # inputs d, psi = 0, r (as the map's)
        return [[dbar, 0.0, float(rho_of(m, s, ball=False))] for s in S]

    S = [0.0] * W
    for _ in range(_ITERATIONS if m.smc else 0):
        U = envelope(S)
        new = np.maximum.accumulate([envelope_sum(chunks["s"], U, k, 0.0) for k in range(W)])
        done = np.allclose(new, S, rtol=1e-12, atol=0.0)
        S = new.tolist()
        if done:
            break
    U = envelope(S)
    return float(max(envelope_sum(chunks["y"], U, k, 0.0) for k in range(W)))


def dominated(
    m: AdaptiveModel, chunks: dict[str, list[list[Any]]], dbar: float, above: float | None
) -> str | None:
    """Why the search on model *m* and *chunks* cannot end at or below *above* (its floor is
    higher), or None (no *above*, or the search might). Against a bound proven by another
    method, pass that bound times ``1 + MARGIN``; against another claim's float peak (a claim
    the caller already has, which a claim above it could only follow), the peak itself."""
    if above is None:
        return None
    floor = peak_floor(m, chunks, dbar)
    if floor > above:
        return (
            f"not searched: every claim on {len(chunks['y'][0])} windows has a peak of at least "
            f"{floor:.6g} (its disturbance and compensator terms alone), above {above:.6g}, "
            "what it would have to beat"
        )
    return None


#: The coarse factors of :func:`lowest_floor`; then every 0.01 within 0.04 of the lowest.
FLOOR_COARSE = tuple(round(0.05 * k, 2) for k in range(1, 21))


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


def model_and_chunks(
    problem: WorstCaseProblem, c: float, windows: int, centre: np.ndarray | None = None
) -> tuple[AdaptiveModel, dict[str, list[list[float]]]] | Failed:
    """The model at ``c`` (frozen at *centre* when given) and its float chunk norms on
    *windows* windows, or why not (the transformed frozen loop unstable)."""
    model = build_model(problem.loop, Fraction(c).limit_denominator(1000), centre=centre)
    if isinstance(model, Failed):
        return model
    if not np.all(np.linalg.eigvals(model.Af).real < 0):
        return Failed(UNSTABLE, f"the transformed frozen loop is unstable at c = {c}")
    return model, chunks_float(model, float(problem.horizon), windows)


def _floor_at(problem: WorstCaseProblem, c: float, windows: int) -> float:
    """The floor (:func:`peak_floor`) of the windowed claims at one ``c`` (inf where the
    transformed frozen loop is unstable)."""
    got = model_and_chunks(problem, c, windows)
    if isinstance(got, Failed):
        return math.inf
    value = peak_floor(*got, float(problem.dbar))
    return value if math.isfinite(value) else math.inf


def lowest_floor(
    problems: WorstCaseProblem | Sequence[WorstCaseProblem], windows: int
) -> tuple[float, float] | None:
    """``(c, floor)`` with the lowest floor on :data:`FLOOR_COARSE` and then on the hundredths
    within 0.04 of its lowest, or None where every one is unstable. Given several *problems*
    (the plants of a box), the floor of a ``c`` is the largest of theirs. Each floor costs a
    float model and its chunk norms (about 15 ms on the paper study); nothing here is proven."""
    group = [problems] if isinstance(problems, WorstCaseProblem) else list(problems)

    def floor(c: float) -> float:
        return max(_floor_at(problem, c, windows) for problem in group)

    coarse = {c: floor(c) for c in FLOOR_COARSE}
    best = min(coarse, key=lambda c: (coarse[c], c))
    if not math.isfinite(coarse[best]):
        return None
    fine = {round(best + 0.01 * k, 2) for k in range(-4, 5)} - set(coarse)
    floors = {**coarse, **{c: floor(c) for c in fine if 0 < c <= 1}}
    c = min(floors, key=lambda c: (floors[c], c))
    return c, floors[c]
