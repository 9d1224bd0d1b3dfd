r"""A certified worst-case bound of an adaptive loop over a whole box of plants.

The box (the study's ``[uncertainty]``) is the continuum of one-mode plants

.. math::

    \ddot\eta + 2\zeta\omega\dot\eta + \omega^2\eta = b(u + d), \qquad y = c\,\eta, \qquad
    \omega = s_\omega\omega_n,\ \zeta = s_\zeta\zeta_n,\ b = s_k b_n,

for every real :math:`(s_\omega, s_\zeta, s_k)` in the box
(:func:`workbench.verify.regions.perturbed` gives one of them). The argument is **branch and
bound over sub-boxes**, each sub-box certified as a whole, never by sampling:

* For a sub-box, take its centre plant :math:`(A_c, b_c)` (the loop is built with it). Every plant
  of the sub-box is exactly the centre plant plus the input :math:`w = \Delta a^T x_p + \Delta b
  (u + d)` on the acceleration row, and :math:`|\Delta a_j|`, :math:`|\Delta b|` are bounded over
  the sub-box in exact rational arithmetic (:func:`perturbation_of`: :math:`\omega^2`,
  :math:`\zeta\omega` and :math:`b` are monotone in the scales, so their extremes are at the
  corners).
* The excursion fixed point of :mod:`workbench.worstcase.certify.adaptive.search` is closed with
that
  fourth bounded input (:mod:`workbench.worstcase.certify.adaptive.excursion`), searched in floats
  and re-checked in exact and ball arithmetic. Its bound holds for every plant of the sub-box.
* A sub-box whose fixed point does not close is split in two along the axis whose perturbation
  gain weighs most, until it closes or the budget of certificates is spent.

The box's bound is the largest bound of the leaves; it is ``certified`` only when the leaves cover
the whole box and every leaf is certified. Otherwise the bound is None, with the covered fraction
and the reason. The driver that splits, tightens and checks the cover is
:func:`workbench.worstcase.certify.box.branch_and_bound.box_bound`.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.worstcase.certify.adaptive.model import PlantPerturbation
from workbench.worstcase.certify.box.cells import AXES, SubBox, split_axis
from workbench.worstcase.certify.certificate import Failed

METHOD = "branch_and_bound_excursion_fixed_point"


def _exact(x: float) -> Fraction:
    return Fraction(float(x))


def family_base(plant: Any) -> tuple[Fraction, Fraction, Fraction, Fraction]:
    """``(omega_n, zeta_n, b_n, c_n)`` of the box's base plant, exact (the floats it carries)."""
    from workbench.verify.regions import _modal_gains

    b, c, _tip = _modal_gains(plant)
    return (
        _exact(plant.natural_frequencies_rad_s[0]),
        _exact(plant.damping_ratios[0]),
        _exact(b),
        _exact(c),
    )


def perturbation_of(base: Any, centre_setup: dict[str, Any], box: SubBox) -> PlantPerturbation:
    """Proven bounds on how far any plant of *box* is from the loop's centre plant.

    *base* is the design plant the scales apply to; *centre_setup* the loop's ``setup["plant"]``
    (the matrices the exact model is built from). Raises :class:`ParameterError` when the centre
    plant is not a member of the family (other rows or the output differ).
    """
    wn, zn, bn, cn = family_base(base)
    A = [[_exact(v) for v in row] for row in centre_setup["A"]]
    Bu = [_exact(v[0]) for v in centre_setup["B_u"]]
    Bd = [_exact(v[0]) for v in centre_setup["B_d"]]
    C = [_exact(v) for v in centre_setup["C"][0]]
    if (
        len(A) != 2
        or A[0] != [0, 1]
        or Bu[0] != 0
        or Bu != Bd
        or C != [cn, 0]
        or any(s <= 0 for r in box.ranges().values() for s in r)
    ):
        raise ParameterError(
            "uncertainty box: the plant must be one mode in (eta, eta_dot) form with positive "
            "scales for the box certificate"
        )
    (wl, wh), (zl, zh), (kl, kh) = box.omega_scale, box.zeta_scale, box.kp_scale
    a1 = -A[1][0]  # centre omega^2
    a2 = -A[1][1]  # centre 2 zeta omega
    w2 = [(wn * s) ** 2 for s in (wl, wh)]  # omega^2 is increasing in s_omega > 0
    zw = [2 * zn * wn * sz * sw for sz, sw in ((zl, wl), (zh, wh))]  # increasing in both
    bs = [bn * s for s in (kl, kh)]  # linear in s_k
    return PlantPerturbation(
        row=1,
        state_gains=(max(abs(v - a1) for v in w2), max(abs(v - a2) for v in zw)),
        input_gain=max(abs(v - Bu[1]) for v in bs),
    )


def _centre_problem(study: Any, box: SubBox, controller: str) -> tuple[Any, PlantPerturbation]:
    """The worst-case problem on *box*'s centre plant, and the perturbation that covers *box*."""
    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for
    from workbench.verify.regions import perturbed
    from workbench.worstcase.problem import build_problem

    base = perturbed(plant_for(study, "design"), 1.0, 1.0, 1.0)
    sc = box.centre()
    centre = perturbed(base, sc["omega_scale"], sc["zeta_scale"], sc["kp_scale"])
    loop = build_closed_loop(study, controller=controller, plant=centre)
    problem = build_problem(
        study,
        controller=controller,
        objective="peak",
        loop=loop,
        jit=False,
        simulator=_no_simulator,
    )
    return problem, perturbation_of(base, loop.setup["plant"], box)


def _no_simulator(loop: Any, *, dt: float, n_steps: int) -> Any:
    """No simulator for a sub-box's problem: its certificate only reads the loop, ``dbar``
    and the horizon, and building the RK4 graph over the horizon took a tenth of the box's
    time (the problem's ``simulator`` is None; a search on it fails at once)."""
    return None


def float_weights(study: Any, box: SubBox, controller: str, c: float) -> tuple[float, ...] | None:
    """The input weights ``(dbar, Psi, rho, W)`` at the affine float search's fixed point on
    *box*, or None when it does not close (a screen and a warm start, no proof).

    The first stage of the certificate's float search
    (:func:`~workbench.worstcase.certify.adaptive.search.float_search`).
    """
    from workbench.worstcase.certify.adaptive.claim import search_c
    from workbench.worstcase.certify.adaptive.excursion import weights

    problem, pert = _centre_problem(study, box, controller)
    got = search_c(problem.loop, c, problem.dbar, problem.horizon, perturbation=pert)
    if isinstance(got, Failed) or got.claimed is None:
        return None
    return tuple(float(v) for v in weights(got.model, got.claimed, problem.dbar, ball=False))


def closes_in_floats(study: Any, box: SubBox, controller: str, c: float) -> bool:
    """Whether the float search with the affine storage closes for *box* (a screen, no proof).

    The piecewise storage that follows it starts from this one's multipliers, so it closes at
    least where this does.
    """
    return float_weights(study, box, controller, c) is not None


def pieces_help(study: Any, box: SubBox, controller: str, c: float) -> bool:
    """Whether the piecewise storage tightens the float search's peak on *box* (by 1e-4 or more).

    Only decides how much work the sub-box certificates do (they skip the piecewise storage
    when it does not help on this box); soundness does not depend on it.
    """
    from workbench.worstcase.certify.adaptive.search import float_search

    problem, pert = _centre_problem(study, box, controller)
    _found, scan, _reasons = float_search(problem, c_grid=(c,), perturbation=pert)
    peaks = {r["segments"]: r["peak"] for r in scan if r["peak"] is not None}
    return len(peaks) < 2 or min(v for k, v in peaks.items() if k > 1) < peaks[1] * (1 - 1e-4)


def initial_depth(
    study: Any, whole: SubBox, controller: str, c: float, *, max_depth: int, at_least: int = 0
) -> tuple[int, list[dict[str, Any]]]:
    """How many rounds of :func:`~workbench.worstcase.certify.box.cells.refine` to apply before
    certifying, and the probes made.

    A heuristic that only saves failed certificates (soundness does not depend on it): the
    smallest depth at which the cell of that size *centred on the box's centre* closes in the
    float search (:func:`float_weights`), found by bisection over ``0..max_depth``, but at
    least *at_least* where that cell closes too (a budget that affords finer cells spends them
    on the cover rather than leaving them unused: see :func:`~workbench.worstcase.certify.box.
    branch_and_bound.box_bound`). Each probe keeps the ``weights`` at its fixed point (None
    where it does not close): the warm start of the cells of its size.
    """
    probes: list[dict[str, Any]] = []
    mid = {a: (lo + hi) / 2 for a, (lo, hi) in whole.ranges().items()}

    def cell(depth: int) -> SubBox:
        b = whole
        for _ in range(depth):
            b = b.split(split_axis(b))[0]
        half = {a: (hi - lo) / 2 for a, (lo, hi) in b.ranges().items()}
        return SubBox(**{a: (mid[a] - half[a], mid[a] + half[a]) for a in AXES})

    def probe(depth: int) -> dict[str, Any]:
        start = float_weights(study, cell(depth), controller, c)
        made = {
            "depth": depth,
            "box": cell(depth).to_dict(),
            "closes": start is not None,
            "weights": None if start is None else list(start),
        }
        probes.append(made)
        return made

    lo, hi = 0, max_depth
    while lo < hi:
        d = (lo + hi) // 2
        if probe(d)["closes"]:
            hi = d
        else:
            lo = d + 1
    deeper = min(at_least, max_depth)
    if lo < deeper:
        known = next((p for p in probes if p["depth"] == deeper), None) or probe(deeper)
        if known["closes"]:
            return deeper, probes
    return lo, probes


def _warm_search(problem: Any, pert: PlantPerturbation, c: float, start: Any) -> Any:
    """The affine float search of a sub-box with its multipliers solved once at the input
    weights *start* (no guesses, no re-solving rounds, no fallback)."""
    from workbench.worstcase.certify.adaptive.claim import search_c

    return search_c(
        problem.loop,
        c,
        problem.dbar,
        problem.horizon,
        perturbation=pert,
        start=tuple(float(v) for v in start),
        guesses=(),
        fallback=False,
        rounds=0,
    )


def warm_certificate(
    problem: Any, pert: PlantPerturbation, c: float, start: tuple[float, ...]
) -> Any:
    """The sub-box certificate searched from the input weights *start* (a neighbour's), or None.

    The float search of :func:`~workbench.worstcase.certify.adaptive.claim.search_c` with the
    affine storage, its multipliers solved once at *start* (no guesses, no re-solving rounds):
    the weights at a neighbouring cell's fixed point are close to this cell's, and one solve
    there gives the bound that three solves from a guess give, in a third of the time. Only the
    proposal changes: the candidate goes through the same validated re-check
    (:func:`~workbench.worstcase.certify.adaptive.search._validated`); None when the warm
    search does not close or its re-check fails (the caller then runs the full search).
    """
    from workbench.worstcase.certify.adaptive.search import _validated

    t0 = time.perf_counter()
    got = _warm_search(problem, pert, c, start)
    if isinstance(got, Failed) or got.claimed is None:
        return None
    scan = [{"c": c, "segments": 1, "peak": got.values["Y"], "reason": None, "warm": True}]
    cert = _validated(problem, got, scan, time.perf_counter() - t0, pert)
    return cert if cert.certified else None


def contributions(
    values: dict[str, Any],
    tables: dict[str, Any],
    dbar: float,
    pert: PlantPerturbation,
    box: SubBox,
) -> dict[str, float]:
    """How much of the perturbation bound ``Q`` each axis of *box* carries (floats, a heuristic).

    ``Q = g_1 X_1 + g_2 X_2 + g_b |u|`` at the fixed point (*values*: its ``Psi``, ``rho`` and
    ``Q``; *tables*: the float l1 rows ``xp_1``, ``xp_2``): ``g_1 X_1`` (the frequency's
    ``omega^2``) goes to the frequency, ``g_b |u|`` to ``k_p``, and ``g_2 X_2``
    (``2 zeta omega``) is shared by frequency and damping in proportion to their relative
    widths. Halving an axis roughly halves its share, so
    :func:`~workbench.worstcase.certify.box.cells.split_axis` halves the largest. Only orders the
    splits: soundness does not depend on it.
    """
    try:
        gb = float(pert.input_gain)
        U = [dbar, float(values["Psi"]), float(values["rho"]), float(values["Q"]) + gb * dbar]
        X = [float(np.asarray(tables[f"xp_{j}"], float) @ U) for j in (1, 2)]
    except (KeyError, TypeError, ValueError):
        return {}
    c1, c2 = float(pert.state_gains[0]) * X[0], float(pert.state_gains[1]) * X[1]
    cb = max(0.0, float(values["Q"]) - c1 - c2)
    rel = {a: float((hi - lo) / ((hi + lo) / 2)) for a, (lo, hi) in box.ranges().items()}
    both = rel["omega_scale"] + rel["zeta_scale"]
    share = rel["zeta_scale"] / both if both > 0 else 0.0
    return {
        "omega_scale": c1 + (1 - share) * c2,
        "zeta_scale": share * c2,
        "kp_scale": cb,
    }


def _weights_of(values: dict[str, Any], dbar: float, pert: PlantPerturbation) -> list[float]:
    """The input weights ``(dbar, Psi, rho, W)`` at a fixed point's *values* (a warm start)."""
    W = float(values["Q"]) + float(pert.input_gain) * dbar
    return [dbar, float(values["Psi"]), float(values["rho"]), W]


def _proposal(problem: Any, got: Any, c: float, t0: float) -> dict[str, Any]:
    """The warm search *got*'s unproven candidate as plain lists (picklable, journal-keyable):
    exactly what :func:`warm_certificate` would hand to the validated re-check."""
    from workbench.worstcase.certify.adaptive.search import unproven_candidate

    scan = [{"c": c, "segments": 1, "peak": got.values["Y"], "reason": None, "warm": True}]
    cert = unproven_candidate(problem, got, scan, time.perf_counter() - t0)
    return {
        "arrays": {k: np.asarray(v, float).tolist() for k, v in cert.arrays.items()},
        "details": cert.details,
    }


def rechecked_proposal(problem: Any, pert: PlantPerturbation, proposal: dict[str, Any]) -> Any:
    """The certificate of a screen's *proposal* (:func:`_proposal`) after the validated re-check,
    or None when the re-check fails.

    The re-check is the one every sub-box certificate passes
    (:func:`~workbench.worstcase.certify.adaptive.recheck.recheck_adaptive` on the model rebuilt
    exactly from *problem*'s loop and the perturbation *pert* derived from the box, never from the
    proposal): the proposal only saves repeating the float search that found it.
    """
    from workbench.worstcase.certify.adaptive.recheck import certified, recheck_adaptive
    from workbench.worstcase.certify.adaptive.search import ASSUMPTIONS
    from workbench.worstcase.certify.adaptive.search import METHOD as ADAPTIVE
    from workbench.worstcase.certify.certificate import BoundCertificate

    arrays = {k: np.asarray(v, float) for k, v in proposal["arrays"].items()}
    details = dict(proposal["details"])
    peak = float(details["fixed_point"]["Y"])
    cert = BoundCertificate(
        bound=peak,
        certified=False,
        method=ADAPTIVE,
        assumptions=ASSUMPTIONS,
        arrays=arrays,
        details=details,
    )
    check = recheck_adaptive(problem, cert, perturbation=pert)
    if not check.ok or check.bound is None:
        return None
    cand: dict[str, float | None] = {f"{ADAPTIVE} (float)": peak, ADAPTIVE: check.bound}
    return certified(cert, check, method=ADAPTIVE, assumptions=ASSUMPTIONS, candidates=cand)


def screen_sub_box(task: tuple[Any, ...]) -> dict[str, Any]:
    """Picklable unit: the float search of one sub-box, no proof (``certified`` is false).

    *task* is ``(study, ranges, controller, c_grid, pieces, start)`` as for
    :func:`certify_sub_box`. The affine float search, warm started from *start* (else from the
    guesses), gives ``bound``, the peak it claims (None when it does not close), with its
    ``weights``, :func:`contributions` and ``candidate``, the proposal that search makes to the
    validated re-check (plain lists). The branch and bound uses it to decide which cells to
    keep; a kept cell is then certified by :func:`certify_sub_box` from that proposal (its
    re-check only: the float search is this one), and only that certificate's bound counts.
    """
    study, ranges, controller, c_grid, *rest = task
    start = rest[1] if len(rest) > 1 else None
    t0 = time.perf_counter()
    box = SubBox.of(ranges)
    problem, pert = _centre_problem(study, box, controller)
    c = float(c_grid[-1])
    got = None
    if start is not None:
        got = _warm_search(problem, pert, c, start)
    closed = got is not None and not isinstance(got, Failed) and got.claimed is not None
    return {
        "box": box.to_dict(),
        "bound": float(got.values["Y"]) if closed else None,  # type: ignore[union-attr]
        "certified": False,
        "screened": True,
        "candidate": _proposal(problem, got, c, t0) if closed else None,
        "reason": "float search only (no re-check)"
        if closed
        else "the warm float search does not close",
        "start": None if start is None else [float(v) for v in start],
        "weights": _weights_of(got.values, problem.dbar, pert) if closed else None,  # type: ignore[union-attr]
        "contributions": contributions(got.values, got.table, problem.dbar, pert, box)  # type: ignore[union-attr]
        if closed
        else {},
        "wall_s": time.perf_counter() - t0,
    }


def certify_sub_box(task: tuple[Any, ...]) -> dict[str, Any]:
    """Picklable unit: the certificate of one sub-box (``{box, bound, certified, reason, ...}``).

    *task* is ``(study, ranges, controller, c_grid)``, optionally followed by ``pieces``
    (:func:`~workbench.worstcase.certify.adaptive.search.adaptive_bound`'s, default True) and
    ``start``, input weights to warm-start the affine search from (:func:`warm_certificate`,
    tried first when ``pieces`` is false; the full search runs when it gives no certificate),
    then optionally ``proposal``, a screen's candidate (:func:`screen_sub_box`), which is
    re-checked before anything is searched (:func:`rechecked_proposal`; the warm and the full
    search follow when its re-check fails). The record keeps ``start`` (so the same certificate
    can be recomputed), ``warm`` (whether the warm search or a proposal gave it), the
    ``weights`` at its fixed point (a warm start for its halves) and the axes'
    :func:`contributions`.
    """
    from workbench.worstcase.certify.adaptive.search import adaptive_bound

    study, ranges, controller, c_grid, *rest = task
    pieces = bool(rest[0]) if rest else True
    start = rest[1] if len(rest) > 1 else None
    proposal = rest[2] if len(rest) > 2 else None
    t0 = time.perf_counter()
    box = SubBox.of(ranges)
    problem, pert = _centre_problem(study, box, controller)
    cert = None
    if proposal is not None and not pieces:
        cert = rechecked_proposal(problem, pert, proposal)
    if cert is None and start is not None and not pieces:
        cert = warm_certificate(problem, pert, float(c_grid[-1]), tuple(start))
    warm = cert is not None
    if cert is None:
        cert = adaptive_bound(problem, c_grid=c_grid, perturbation=pert, pieces=pieces)
    fp = cert.details.get("fixed_point", {}) if cert.certified else {}
    tables = {k[len("l1_float_") :]: v for k, v in cert.arrays.items() if k.startswith("l1_float_")}
    return {
        "box": box.to_dict(),
        "bound": cert.bound if cert.certified else None,
        "certified": bool(cert.certified),
        "reason": None if cert.certified else cert.reason,
        "gains": {
            "omega_sq": float(pert.state_gains[0]),
            "two_zeta_omega": float(pert.state_gains[1]),
            "b": float(pert.input_gain),
        },
        "perturbation_bound": fp.get("Q"),
        "c": cert.details.get("c"),
        "start": None if start is None else [float(v) for v in start],
        "warm": warm,
        "weights": _weights_of(fp, problem.dbar, pert) if fp else None,
        "contributions": contributions(fp, tables, problem.dbar, pert, box) if fp else {},
        "wall_s": time.perf_counter() - t0,
    }
