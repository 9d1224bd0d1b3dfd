r"""Continuation in dbar: the windowed float search carried up from a smaller dbar that closes.

Where the windowed fixed point diverges from a cold start (the loop frozen at
:math:`\theta(0)`, then re-centred from what that claim proves), no claim is there to re-centre
from. The frozen centre :math:`\theta_c` is a free parameter of the argument (see
:mod:`workbench.worstcase.certify.adaptive.windowed.argument` and the docs' *A frozen centre
other than* :math:`\theta(0)`), so any centre may be tried, and the one that a smaller dbar's
claim proves is a good guess: theta drifts the same way, a little farther. The search starts at
the largest :math:`\bar d_0 = \bar d\,q^k` (``START_RATIO``) where the plain search closes, and
walks up to :math:`\bar d` in steps of at most ``STEP`` of it, each search frozen at the centre of
the range of :math:`\theta(T)` the last claim proves, a step that diverges halved (at most
``HALVINGS`` times); at :math:`\bar d` the claim is re-centred as every windowed claim is.

Each step is seeded by the last claim scaled up (:func:`seed_for`): where the plain multipliers
diverge, the search tries the storages constrained by psi's bound from that seed
(:func:`~workbench.worstcase.certify.adaptive.windowed.claim.constrained`), and after a step
that needed them only those. A step that diverges at the last claim's centre is tried once more
at that centre moved ahead (:func:`ahead`, ``AHEAD``) before it is halved.

Only the claim at :math:`\bar d` itself is a candidate, and it is re-checked like any other
(its centre stored in ``bound_details.centre``): the claims at the smaller dbar values only
propose the centre and prove nothing. Measured on the paper study (16 windows): mrac, cold,
closes up to dbar 2 and diverges from 2.25; carried from 2 it closes at 2.25, 2.5, 2.6 and 2.7
(diverges at 2.75), ``mrac_smc`` (c = 0.66) up to 2.75. Where the walk stops close to dbar
(``FINER_REACH``), one search on twice the windows at dbar itself follows (not re-centred:
measured on dbar 3, two re-centrings on 32 windows cost 10 s and tightened by 2e-4).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive.windowed.argument import proven_centre
from workbench.worstcase.certify.certificate import Failed
from workbench.worstcase.problem import WorstCaseProblem

#: The start is the largest ``dbar * START_RATIO**k``, k = 1 .. STARTS, where the plain search
#: closes.
START_RATIO = 0.8
STARTS = 4
#: Steps up to dbar: at most this share of it, ...
STEP = 0.1
#: ... a step whose search diverges halved at most this many times (then the walk stops).
HALVINGS = 2
#: Where the walk stops at or above this share of dbar, one search at dbar itself on twice the
#: windows, frozen at the last claim's centre (finer windows close where the coarser diverge
#: late). Measured on the paper study at dbar 3: ``mrac_smc``'s walk (16 windows) stops at
#: 2.97 and 32 windows close at 3; mrac's at 2.73, and 32 windows close at 2.8 but not at 3.
FINER_REACH = 0.9


#: How a claim at dbar is scaled up to seed the constrained multipliers at ``q dbar``
#: (:func:`seed_for`): the excursion grows like ``dbar^2`` (the adaptation integrals are
#: quadratic), ``s`` like dbar, ``psi`` (excursion times regressor) like ``dbar^3``, each with
#: this much room.
SEED_ROOM = (1.2, 1.1, 1.2)


def seed_for(got: Any, q: float, centre: Any) -> list[list[float]]:
    """The seed at ``q dbar`` for the loop frozen at *centre*, from the claim *got* at dbar (rows
    ``(delta..., S, Psi)``): scaled up (:data:`SEED_ROOM`), each excursion bound measured from
    the new centre (``|new centre - old centre|`` added, the triangle inequality); a guess,
    nothing proven."""
    m = got[0].model
    na = len(m.active)
    old = np.asarray(m.theta0 if m.centre is None else m.centre, float)
    moved = [abs(float(centre[i]) - float(old[i])) for i in m.active]
    a, b, g = SEED_ROOM
    return [
        [v * q**2 * a + dv for v, dv in zip(row[:na], moved, strict=True)]
        + [row[na] * q * b, row[na + 1] * q**3 * g]
        for row in got[1]
    ]


#: Where the search at the last claim's centre diverges, it is tried once more at that centre
#: moved ahead (:func:`ahead`) before the step is halved.
AHEAD = True


def ahead(got: Any, q: float) -> Any:
    """The centre for ``q dbar`` from the claim *got* at dbar: theta(0) plus the offset of the
    centre its claim proves, scaled by ``q^2`` (the drift grows like ``dbar^2``)."""
    m = got[0].model
    theta0 = np.asarray(m.theta0, float)
    return theta0 + (proven_centre(m, got[2]) - theta0) * q**2


def continued(
    problem: WorstCaseProblem,
    c: float,
    count: int,
    scan: list[dict[str, Any]],
    reasons: list[str],
    *,
    search: Callable[..., Any],
    recentre: Callable[..., list[tuple[float, Any]]],
) -> tuple[list[tuple[float, Any]], dict[str, Any] | None]:
    """Claims at ``problem.dbar`` on *count* windows at factor *c*, carried up from a smaller
    dbar (see the module documentation): ``([(peak, search), ...], continuation details)``,
    tightest first, or ``([], None)`` with the reason in *reasons*. Every search is in *scan*
    (with its ``dbar`` and ``"continuation": True``). *search* and *recentre* are the windowed
    search's float search of one ``c`` and its re-centring
    (:mod:`~workbench.worstcase.certify.adaptive.windowed.search`). Nothing here is proven."""
    target = float(problem.dbar)

    def run(dbar: float, centre: Any, windows: int, seed: Any = None, plain: bool = True) -> Any:
        step_problem = problem if dbar == target else problem.with_dbar(dbar)
        got = search(step_problem, c, windows, centre, seed=seed, plain=plain)
        entry: dict[str, Any] = {"windows": windows, "c": c, "dbar": dbar, "continuation": True}
        if centre is not None:
            entry["centre"] = [float(v) for v in centre]
        if isinstance(got, Failed):
            scan.append({**entry, "peak": None, "reason": got.reason})
        else:
            scan.append({**entry, "peak": float(max(got[2]["Y"])), "reason": None})
        return got

    start: tuple[float, Any] | None = None
    for k in range(1, STARTS + 1):
        d0 = round(target * START_RATIO**k, 12)  # 1.76, not 1.7600000000000002
        got = run(d0, None, count)
        if not isinstance(got, Failed):
            start = (d0, got)
            break
    if start is None:
        reasons.append(
            f"continuation, c = {c}: the plain search closes at none of dbar * "
            f"{START_RATIO}^1..{STARTS} on {count} windows"
        )
        return [], None
    dbar, got = start
    walked = [dbar]
    step = (target - dbar) / math.ceil((target - dbar) / (STEP * target) - 1e-12)
    halvings, finer = 0, False
    while dbar < target:
        nxt = min(target, round(dbar + step, 12))
        if target - nxt < 1e-9 * target:
            nxt = target
        q = nxt / dbar
        centres = [proven_centre(got[0].model, got[2])]
        if AHEAD:
            centres.append(ahead(got, q))
        # once a step needed the constraint, the plain multipliers diverge beyond it too
        plain = got[0].constraint is None
        for centre in centres:
            trial = run(nxt, centre, count, seed_for(got, q, centre), plain)
            if not isinstance(trial, Failed):
                break
        if isinstance(trial, Failed):
            if halvings < HALVINGS:
                step, halvings = step / 2, halvings + 1
                continue
            why = (
                f"continuation, c = {c}: carried from dbar {start[0]:.4g} to {dbar:.4g} "
                f"on {count} windows; at {nxt:.4g}: {trial.reason}"
            )
            if dbar < FINER_REACH * target:
                reasons.append(why)
                return [], None
            carried = run(target, proven_centre(got[0].model, got[2]), 2 * count)
            if isinstance(carried, Failed):
                reasons.append(f"{why}; at {target:.4g} on {2 * count} windows: {carried.reason}")
                return [], None
            finer, got, count = True, carried, 2 * count
            walked.append(target)
            break
        dbar, got = nxt, trial
        walked.append(dbar)
    peak = float(max(got[2]["Y"]))
    found = [(peak, got)]
    before = len(scan)
    if not finer:  # (on the finer cut each re-centring costs 5 s, for 2e-4 on dbar 3)
        found += recentre(problem, (peak, got), count, scan)
    for entry in scan[before:]:  # the re-centrings at dbar belong to the continuation too
        entry.update({"dbar": target, "continuation": True})
    details = {"from_dbar": start[0], "dbars": walked, "c": c, "windows": count}
    return sorted(found, key=lambda f: f[0]), details
