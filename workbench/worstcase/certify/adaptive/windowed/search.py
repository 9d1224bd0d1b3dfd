"""The float search of the windowed certificate (the argument:
:mod:`workbench.worstcase.certify.adaptive.windowed.argument`): which claims to search (window
counts, loop-transformation factors ``c``, the lowest floor's ``c``, re-centrings, the
continuation in dbar), each one searched by
:func:`~workbench.worstcase.certify.adaptive.windowed.claim.claim_at`, and the closing claims
handed, tightest first, to
:func:`~workbench.worstcase.certify.adaptive.windowed.recheck.recheck_windowed`.
Nothing here is proven; :func:`windowed_bound` keeps only what the re-check passes.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.worstcase.certify.adaptive import attempts
from workbench.worstcase.certify.adaptive.recheck import certified
from workbench.worstcase.certify.adaptive.windowed.argument import (
    ASSUMPTIONS,
    METHOD,
    Windowed,
    WindowFailed,
    proven_centre,
)
from workbench.worstcase.certify.adaptive.windowed.claim import KEEP, claim_at, constrained
from workbench.worstcase.certify.adaptive.windowed.continuation import continued, seed_for
from workbench.worstcase.certify.adaptive.windowed.floor import MARGIN, lowest_floor
from workbench.worstcase.certify.adaptive.windowed.recheck import recheck_windowed
from workbench.worstcase.certify.certificate import DOMINATED, BoundCertificate, Failed
from workbench.worstcase.problem import WorstCaseProblem

__all__ = ["C_GRID", "WINDOWS", "windowed_bound"]

#: Window counts tried in turn: the finer cut only where the coarser one does not close (it
#: costs twice the validated norms and storage pieces).
WINDOWS = (8, 16)
#: Loop-transformation factors (``mrac_smc``): the first, and where it does not close every
#: other one, the tightest that closes kept. Measured: on the paper study 0.9 closes tighter
#: than 0.5 at every dbar; where 0.9 diverges, no value bounds tightest everywhere (one strongly
#: sliding design of the coverage benchmark: 0.04695 at 0.7 against 0.07681 at 0.5; a weakly
#: sliding one: 0.2462 at 0.7 against 0.1569 at 0.5), and 0.8 and 1.0 diverged on every design
#: where 0.9 did.
C_GRID = (0.9, 0.7, 0.6, 0.5)
#: With *descend* (:func:`windowed_bound`; the dispatcher sets it where the single fixed point
#: did not close, i.e. where the adaptation moves theta far), after the first ``c`` closes these
#: are tried in turn while each tightens the float peak by more than DESCEND_GAIN. Measured on
#: the paper study's mrac_smc (8 windows, certified): at dbar 1 0.9 is the tightest (0.17149,
#: the single fixed point closes there), at dbar 2 0.7 (0.392102 against 0.404111 at 0.9,
#: 0.397267 at 0.8, 0.393080 at 0.6), at dbar 1.5 0.8 (0.273813).
DESCEND = (0.8, 0.7, 0.6, 0.5)
DESCEND_GAIN = 1e-3
#: With *descend*, the re-centred searches (:func:`_recentred`) run on the next window count of
#: *windows* (16 after 8), at the tightest claim's ``c``, and on the first count only where the
#: finer one closes no tighter than the plain claim: where the adaptation moves theta far, the
#: finer cut tightens the bound. Measured on the paper study's mrac_smc at dbar 2 (c = 0.7):
#: re-centred on 8 windows 0.392102, on 16 0.389160 (32 windows: 0.387248 at three times the
#: time); at dbar 1.5 0.273813 -> 0.272758. mrac there diverges on 8 windows and closes on 16
#: alone, unchanged.
REFINE = True
#: Where the single fixed point closes, the windowed search also tries its tightest ``c``, first
#: (``C_GRID`` then runs as without it). Measured on the tiny design of the tests (2 s horizon,
#: eta 2.7): the single fixed point is tightest at c = 1 (0.041202); the windowed claim at 0.9 is
#: 0.043486 and at 1 0.041047 (found 0.040970). On the paper study's ``mrac_smc`` at dbar 0.25
#: and 0.5 the single fixed point is tightest at 1 too; at dbar 1 at 0.9, and nothing changes
#: there. It must not replace the grid: where the single fixed point is tightest at 0.5 and
#: 0.9 diverges, 0.7 is the windowed search's tightest on six designs of ``certified_coverage``
#: (0.0468 against 0.0768 at 0.5), and stopping at the first ``c`` that closes lost that.
FIRST_C = True
#: Where the grid's factors all diverge or its tightest closes well above the floor of another
#: ``c``, the ``c`` with the lowest floor (:func:`lowest_floor`, found on the first count and
#: tried on the finer ones too) is one more candidate: it is searched where its floor lies below
#: every claim so far by more than FLOOR_PROMISE (relative), or where no claim closed. The floor
#: leaves out the adaptation's terms only, so where the compensator's remainder dominates, the
#: ``c`` that minimises it is where the claims are lowest too, and the floor falls steeply on one
#: side of its minimum (the grid's tenths miss it). Measured on ``certified_coverage``: the one
#: design no ``c`` of either grid closed is certified at c = 0.17 (0.20933, found 0.15182); 33 of
#: the other 63 get tighter, by up to 14.4 % (the loosest from found/bound 0.384 to 0.418), none
#: looser; the benchmark's time is unchanged (471 s). Paper study, ``mrac_smc``: dbar 1
#: 0.171491 -> 0.171314 (c = 0.88), 1.5 0.272774 -> 0.272458 (0.77), 2 0.389142 -> 0.388427
#: (0.66), 1 to 4 s more each. A 1 % promise cost ``workbench design`` 12 s more (97.4 s
#: against 85.1 s) for a 1.3 % tighter chosen bound; at 2 % its time and bounds are as before.
FLOOR_C = True
FLOOR_PROMISE = 2e-2
#: Where no claim closed and no other method bounds the loop (the single fixed point did not
#: close), the search on the finest count is carried up from a smaller dbar that closes, at the
#: ``c`` with the lowest floor (:mod:`~workbench.worstcase.certify.adaptive.windowed.continuation`).
#: Measured on the paper study (dbar where the cold search diverges): see that module.
CONTINUE = True

#: A finer cut is tried only when the coarser one diverged no earlier than this share of its
#: windows: a fixed point that leaves early is not saved by finer windows (measured on the
#: paper study), and each attempt costs seconds.
LATE = 0.75
#: Float re-centrings tried from the best claim (:func:`_recentred`): the tightest is kept,
#: and a further one is tried only after one that tightened the bound by more than
#: RECENTRE_GAIN.
RECENTRE = 2
RECENTRE_GAIN = 2e-3
#: The tightest claim of a window count is searched once more with psi constrained by its own
#: claim (:func:`_constrained`), and kept first where it is tighter.
CONSTRAIN = True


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
        if r.mu is not None:
            arrays[f"mu_{key}"] = np.asarray(r.mu, float)
    if w.constraint is not None:
        arrays["psi_assumed"] = np.asarray(w.constraint.assumed, float)
        arrays["psi_split"] = np.asarray(w.constraint.split, float)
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
    if w.constraint is not None:
        details["psi_constrained"] = True
    return BoundCertificate(
        bound=float(max(info["Y"])),
        certified=False,
        method=METHOD,
        assumptions=ASSUMPTIONS,
        arrays=arrays,
        details=details,
    )


@attempts.remembering
def windowed_bound(
    problem: WorstCaseProblem,
    *,
    windows: tuple[int, ...] = WINDOWS,
    c_grid: tuple[float, ...] = C_GRID,
    centred: bool = True,
    descend: bool = False,
    beat: float | None = None,
    first_c: float | None = None,
) -> BoundCertificate:
    """Certified bound of an ``mrac``/``mrac_smc`` problem by the windowed argument.

    For each window count of *windows* in turn (until one certifies) the float search tries
    the first loop-transformation factor ``c`` of *c_grid* and, where it does not close, every
    other one (``mrac_smc``; ``mrac`` has none; the finer counts only the first ``c``); where
    the first closes and *descend* is set, the smaller ``c`` of :data:`DESCEND` while each
    tightens the float peak (first count only), and
    hands the closing claims, tightest first, to :func:`recheck_windowed`; ``certified`` only
    when that passes, else ``bound`` is None with the reason of every count and ``c`` tried.
    With *centred* (default) the best claim is also searched with the loop frozen at the
    centre of the range it proves for theta (:func:`_recentred`; with *descend*, on the next
    window count of *windows*, see :data:`REFINE`); the candidates are
    re-checked tightest first (the centred one when it is tighter in floats) and the first
    that passes is kept; every attempt is in ``details["scan"]``.

    *beat* (the dispatcher gives the single fixed point's certified bound) skips every search
    whose floor (:func:`~workbench.worstcase.certify.adaptive.windowed.floor.dominated`) shows
    it cannot end below it, or below the best claim already found; a skipped search counts as
    one that diverged late (the finer count is considered, and skipped in turn where its own
    floor is too high). *first_c* (the single fixed point's tightest ``c``) is one more
    candidate, tried before *c_grid*, which then runs as without it (its first, and the others
    where the first does not close): the windowed search's set of claims only grows, so its
    tightest is at least as tight (measured: see :data:`FIRST_C`). Last, on every count, the
    ``c`` with the lowest floor (:func:`lowest_floor`, found on the first count) where it
    promises to tighten the claims or none closed (:data:`FLOOR_C`; listed in the scan with its
    ``lowest_floor``). Where nothing was certified, *descend* is set and there is no *beat*,
    the finest count's search is carried up from a smaller dbar (:data:`CONTINUE`; the claims at
    ``problem.dbar`` re-checked like the others, ``details["continuation"]`` saying from where).
    """
    t0 = time.perf_counter()
    if problem.controller not in ("mrac", "mrac_smc"):
        return BoundCertificate.none(METHOD, f"not an adaptive loop: {problem.controller}")
    smc = bool(problem.loop.setup["controller"]["smc"]["enabled"])
    smc = smc and float(problem.loop.setup["controller"]["smc"]["eta"]) > 0
    grid = c_grid if smc else (0.0,)
    # the single fixed point's c: one more candidate, tried first; the grid runs as without it
    first = (first_c,) if smc and FIRST_C and first_c is not None and first_c != grid[0] else ()
    grid = tuple(c for c in grid if c not in first)
    # a claim must end below beat (proven by another method) by more than the floor's error
    ceiling = [] if beat is None else [beat * (1.0 + MARGIN)]
    scan: list[dict[str, Any]] = []
    reasons: list[str] = []
    late = True  # whether the last cut diverged late enough for a finer one to be tried
    floor_c: tuple[float, float] | None = None  # (c, its floor) where searched on the first cut
    for n_count, count in enumerate(windows):
        if not late:
            reasons.append(
                f"{count} windows not tried: the fixed point on {windows[n_count - 1]} windows "
                f"diverges before {LATE:.0%} of the horizon"
            )
            break
        late = False
        found: list[tuple[float, Any]] = []
        # a finer cut only at the first c of the grid (and first_c); the grid's others only
        # where its first does not close, and then all of them (see C_GRID)
        first_closed = False
        for c in first + (grid[:1] if n_count else grid):
            if first_closed and c in grid[1:]:
                break
            closed, diverged_late = _try_c(problem, c, count, found, ceiling, scan, reasons)
            late = late or diverged_late
            first_closed = first_closed or (closed and c == grid[0])
        if descend and smc and not n_count and first_closed:  # no other c was tried
            _descend(problem, grid[0], count, found, scan)
        if smc and FLOOR_C and not n_count:  # one more candidate: the lowest floor's c
            floor_c = _floor_candidate(problem, count, found, scan)
        if floor_c is not None:  # tried on the finer cuts too, beside the grid's first
            _, diverged_late = _try_c(
                problem, floor_c[0], count, found, ceiling, scan, reasons,
                {"lowest_floor": floor_c[1]},
            )  # fmt: skip
            late = late or diverged_late
        found.sort(key=lambda f: f[0])
        # with descend, the re-centred search runs on the next, finer cut (see REFINE)
        refine = REFINE and descend and n_count + 1 < len(windows)
        fine = windows[n_count + 1] if refine else count
        if centred and found:  # the centred claim first when it is tighter in floats
            centre = _recentred(problem, found[0], fine, scan, ceiling)
            if fine != count and not centre:  # the finer cut closes no tighter: as before
                centre = _recentred(problem, found[0], count, scan, ceiling)
            found = sorted(centre + found, key=lambda f: f[0])
        if CONSTRAIN and found:
            found = _constrained(problem, found, scan)
        cert = _first_certified(problem, found, scan, reasons, t0)
        if cert is not None:
            return cert
    if CONTINUE and descend and beat is None:  # no claim closed and no other bound: carry one
        count = windows[-1]
        lowest = lowest_floor(problem, count) if smc else None
        c = grid[0] if lowest is None else lowest[0]
        claims, carried = continued(
            problem, c, count, scan, reasons, search=claim_at, recentre=_recentred
        )
        cert = _first_certified(problem, claims, scan, reasons, t0, {"continuation": carried})
        if cert is not None:
            return cert
    return BoundCertificate.none(METHOD, "; ".join(reasons) or "no candidate")


def _constrained(
    problem: WorstCaseProblem, found: list[tuple[float, Any]], scan: list[dict[str, Any]]
) -> list[tuple[float, Any]]:
    """*found* with, first, the tightest claim's search repeated with psi constrained
    (:func:`~workbench.worstcase.certify.adaptive.windowed.claim.constrained`) where that
    tightens its float peak by more than KEEP; the try goes to *scan*."""
    peak0, got = found[0]
    w = got[0]
    tight = constrained(problem, got)
    entry: dict[str, Any] = {"windows": w.windows, "c": float(w.model.c), "psi_constrained": True}
    if w.model.centre is not None:
        entry["centre"] = [float(v) for v in w.model.centre]
    if isinstance(tight, Failed):
        scan.append({**entry, "peak": None, "reason": tight.reason})
        return found
    peak = float(max(tight[2]["Y"]))
    scan.append({**entry, "peak": peak, "reason": None})
    return [(peak, tight), *found] if peak < peak0 * (1.0 - KEEP) else found


def _first_certified(
    problem: WorstCaseProblem,
    found: list[tuple[float, Any]],
    scan: list[dict[str, Any]],
    reasons: list[str],
    t0: float,
    extra: dict[str, Any] | None = None,
) -> BoundCertificate | None:
    """The first claim of *found* (tightest first) that the validated re-check passes, as the
    certificate (with *extra* in its details), or None (each refusal's reason in *reasons*)."""
    for peak, (w, claimed, info, PL, alpha) in found:
        wall = time.perf_counter() - t0
        cert = _candidate(problem, w, claimed, info, PL, alpha, scan, wall)
        if extra:
            cert.details.update(extra)
        check = recheck_windowed(problem, cert)
        if not (check.ok and check.bound is not None):
            reasons.append(f"{w.windows} windows: validated re-check failed: {check.reason}")
            continue
        cand: dict[str, float | None] = {
            f"{METHOD} (float)": peak if problem.objective in ("peak", "final") else None,
            METHOD: check.bound,
        }
        return certified(cert, check, method=METHOD, assumptions=ASSUMPTIONS, candidates=cand)
    return None


def _try_c(
    problem: WorstCaseProblem,
    c: float,
    count: int,
    found: list[tuple[float, Any]],
    ceiling: list[float],
    scan: list[dict[str, Any]],
    reasons: list[str],
    extra: dict[str, Any] | None = None,
) -> tuple[bool, bool]:
    """Search one ``c`` on *count* windows, to end below every claim in *found* and below
    *ceiling*; the try goes to *scan* (with *extra*), a closing claim to *found*, a failure's
    reason to *reasons*. Returns (closed, failed in a way that lets a finer cut be tried: it
    was dominated or diverged late)."""
    target = min([peak for peak, _ in found] + ceiling, default=None)
    got = claim_at(problem, c, count, above=target)
    entry = {"windows": count, "c": c, **(extra or {})}
    if isinstance(got, Failed):
        reasons.append(f"{count} windows, c = {c}: {got.reason}")
        scan.append({**entry, "peak": None, "reason": got.reason})
        late = got.status == DOMINATED or (
            isinstance(got, WindowFailed) and got.window >= LATE * count
        )
        return False, late
    peak = float(max(got[2]["Y"]))
    scan.append({**entry, "peak": peak, "reason": None})
    found.append((peak, got))
    return True, False


def _floor_candidate(
    problem: WorstCaseProblem,
    count: int,
    found: list[tuple[float, Any]],
    scan: list[dict[str, Any]],
) -> tuple[float, float] | None:
    """``(c, floor)`` of :func:`lowest_floor` where it is worth a search (see :data:`FLOOR_C`):
    not tried yet on *count* windows, and its floor below the tightest claim in *found* by more
    than :data:`FLOOR_PROMISE`, or no claim found; else None."""
    lowest = lowest_floor(problem, count)
    if lowest is None:
        return None
    c, floor = lowest
    if any(e["windows"] == count and e["c"] == c and "centre" not in e for e in scan):
        return None
    best = min((peak for peak, _ in found), default=None)
    if best is not None and not floor < best * (1.0 - FLOOR_PROMISE):
        return None
    return lowest


def _descend(
    problem: WorstCaseProblem,
    first: float,
    count: int,
    found: list[tuple[float, Any]],
    scan: list[dict[str, Any]],
) -> None:
    """Try the :data:`DESCEND` factors below *first* in turn, adding each claim that closes to
    *found* (and every try to *scan*), while each tightens the best float peak by more than
    :data:`DESCEND_GAIN`. Nothing here is proven: the caller re-checks what it keeps."""
    best = min(peak for peak, _ in found)
    for c in (c for c in DESCEND if c < first):
        got = claim_at(problem, c, count, above=best)  # above best it is never the tightest
        if isinstance(got, Failed):
            scan.append({"windows": count, "c": c, "peak": None, "reason": got.reason})
            return
        peak = float(max(got[2]["Y"]))
        scan.append({"windows": count, "c": c, "peak": peak, "reason": None})
        found.append((peak, got))
        if not peak < best * (1.0 - DESCEND_GAIN):
            return
        best = peak


def _recentred(
    problem: WorstCaseProblem,
    plain: tuple[float, Any],
    count: int,
    scan: list[dict[str, Any]],
    ceiling: list[float] | None = None,
) -> list[tuple[float, Any]]:
    """The float search with the loop frozen at the centre of the range of theta(T) that the
    *plain* claim ``(peak, search)`` proves: ``[(peak, search)]`` when it is tighter, else ``[]``.

    The adaptation moves theta mostly one way (theta_1 only down on the paper study), so the
    centre of the proven range halves the largest excursion the frozen loop must carry. The
    search re-centres up to :data:`RECENTRE` times (each time at the centre of the range the
    last one proves) while its bound tightens by more than :data:`RECENTRE_GAIN`; every try is
    in *scan*. A re-centring is not run where its floor shows that it cannot tighten the last
    peak by more than :data:`KEEP` (or end below *ceiling*). Nothing here is proven: the caller
    re-checks what it keeps.
    """
    floor, last = plain
    w, _claimed, source, _PL, _alpha = last
    m = w.model
    best: tuple[float, Any] | None = None
    for _ in range(RECENTRE):
        centre = proven_centre(m, source)
        above = min([floor * (1.0 - KEEP), *(ceiling or [])])
        # seeded by the last claim, on the same cut only (where the plain search diverges)
        seed = seed_for(last, 1.0, centre) if last[0].windows == count else None
        got = claim_at(problem, float(m.c), count, centre, above, seed=seed)
        entry: dict[str, Any] = {"windows": count, "c": float(m.c), "centre": centre.tolist()}
        if isinstance(got, Failed):
            scan.append({**entry, "peak": None, "reason": got.reason})
            break
        peak = float(max(got[2]["Y"]))
        scan.append({**entry, "peak": peak, "reason": None})
        if peak >= floor:
            break
        gain = peak < floor * (1 - RECENTRE_GAIN)
        best, source, floor, last = (peak, got), got[2], peak, got
        if not gain:
            break
    return [] if best is None else [best]
