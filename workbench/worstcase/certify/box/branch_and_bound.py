"""Branch and bound over an uncertainty box: the driver of the sub-box certificates.

:func:`box_bound` covers the study's box with sub-boxes that
:mod:`workbench.worstcase.certify.box.subbox` certifies one at a time (the argument is written
there), splitting those that do not close, then splits the worst leaves further
(:func:`~workbench.worstcase.certify.box.tighten.tighten_worst`). The box's bound is the
largest leaf's, and only when every leaf is certified and the leaves are checked exactly to
tile the box.

What makes the leaves cheap enough to be many (none of it is part of the proof):

* warm starts: a cell's float search solves its dissipation multipliers once, at the input
  weights of a neighbouring fixed point (the probe's for the cells of the cover, the parent's for
  a half), instead of from a guess and two re-solving rounds
  (:func:`~workbench.worstcase.certify.box.subbox.warm_certificate`);
* screening: the tightening decides which halves to keep from the float search alone
  (:func:`~workbench.worstcase.certify.box.subbox.screen_sub_box`) and certifies only the halves
  it keeps, with the full search, so no certificate is spent on a leaf that is split again;
* the split axis: the one that carries most of the leaf's perturbation bound
  (:func:`~workbench.worstcase.certify.box.subbox.contributions`), which on the paper's
  redesign is ``k_p`` as often as the frequency.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from fractions import Fraction
from typing import Any

from workbench.worstcase.certify.box.cells import SubBox, refine, tiles
from workbench.worstcase.certify.box.factor import DEFAULT_C, box_factor
from workbench.worstcase.certify.box.subbox import (
    METHOD,
    certify_sub_box,
    float_weights,
    initial_depth,
    pieces_help,
    screen_sub_box,
)
from workbench.worstcase.certify.box.tighten import TIGHTEN, tighten_worst
from workbench.worstcase.certify.certificate import BoxCertificate

__all__ = ["MAX_BOXES", "box_bound", "certify_leaves"]

MAX_BOXES = 64


def _leaf_task(study: Any, r: dict[str, Any], controller: str, c_grid: Any, pieces: bool) -> tuple:
    """The task certifying screened leaf *r* (:func:`certify_sub_box`): its box, warm start and
    its screen's proposal."""
    return (study, r["box"], controller, c_grid, pieces, r.get("start"), r.get("candidate"))


def _generations(
    study: Any,
    pending: list[tuple[SubBox, Any]],
    unit: Any,
    accept: Any,
    controller: str,
    c_grid: tuple[float, ...],
    pieces: bool,
    budget: int,
    run_tasks: Any,
    run: dict[str, Any],
    label: str,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[tuple[SubBox, Any]], int]:
    """Breadth-first cover of the ``(box, start)`` cells *pending* by *unit* (a certificate or
    a screen), each generation in one batch: ``(leaves, failed, pending, spent)``.

    A cell whose record *accept* takes is a leaf; any other is halved along
    :func:`~workbench.worstcase.certify.box.cells.split_axis` (its halves keep its warm start)
    for the next generation, until *budget* cells are spent.
    """
    leaves: list[dict[str, Any]] = []
    failed: list[dict[str, Any]] = []
    spent = 0
    generation = 0
    while pending and spent < budget:
        batch_cells = pending[: budget - spent]
        rest = pending[len(batch_cells) :]
        tasks = [(study, b.to_dict(), controller, c_grid, pieces, w) for b, w in batch_cells]
        results = run_tasks(
            unit, tasks, label=f"{label} (generation {generation + 1})", **run
        ).finished()
        spent += len(batch_cells)
        generation += 1
        nxt: list[tuple[SubBox, Any]] = list(rest)
        for (b, w), r in zip(batch_cells, results, strict=True):
            if r is not None and accept(r):
                leaves.append(r)
            else:
                nxt += [(h, w) for h in refine([b])]
                failed.append(r or {"box": b.to_dict(), "reason": "worker failed"})
        pending = nxt
    return leaves, failed, pending, spent


def _certified(r: dict[str, Any]) -> bool:
    return bool(r["certified"])


def _closed(r: dict[str, Any]) -> bool:
    return r["bound"] is not None


def certify_leaves(
    study: Any,
    leaves: list[dict[str, Any]],
    controller: str,
    c_grid: tuple[float, ...],
    pieces: bool,
    budget: int,
    run_tasks: Any,
    run: dict[str, Any],
    certify: Any = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[tuple[SubBox, Any]], int, int]:
    """Certify every screened leaf of a cover, all in one batch (both cores busy to the end):
    ``(leaves, failed, pending, rechecked, spent)``.

    Each leaf's task carries its screen's proposal, so its certificate is the validated
    re-check of that proposal (:func:`~workbench.worstcase.certify.box.subbox.certify_sub_box`,
    which searches again, warm then in full, only where the re-check fails). A leaf that still
    does not certify is halved and its halves certified (:func:`_generations`, at most *budget*
    certificates, counted in *spent*), so the leaves keep tiling the box; what is left of it
    then is *pending*. A leaf restored by
    :func:`~workbench.worstcase.certify.box.tighten.coarsened` whose certificate fails or comes
    out above the other leaves' largest is replaced by the leaves it ``refines``, certified in
    a second batch, so undoing a split never raises the box's bound. *rechecked*: the leaves
    handed to those batches. *certify* replaces
    :func:`~workbench.worstcase.certify.box.subbox.certify_sub_box` (same task and record).
    """
    certify = certify or certify_sub_box
    done = [r for r in leaves if r["certified"]]
    todo = [r for r in leaves if not r["certified"]]
    tasks = [_leaf_task(study, r, controller, c_grid, pieces) for r in todo]
    results = run_tasks(certify, tasks, label="box certificates (leaves)", **run).finished()
    rechecked = len(tasks)
    plain = [g for r, g in zip(todo, results, strict=True) if "refines" not in r]
    top = max((g["bound"] for g in done + plain if g is not None and g["certified"]), default=None)
    undone = [  # an undone split whose certificate is not below the other leaves: redo it
        j
        for j, (r, g) in enumerate(zip(todo, results, strict=True))
        if "refines" in r and (g is None or not g["certified"] or top is None or g["bound"] > top)
    ]
    if undone:
        parts = [(j, q) for j in undone for q in todo[j]["refines"]]
        redo = run_tasks(
            certify,
            [_leaf_task(study, q, controller, c_grid, pieces) for _, q in parts],
            label="box certificates (leaves of undone splits)",
            **run,
        ).finished()
        rechecked += len(parts)
        todo = [r for j, r in enumerate(todo) if j not in undone] + [q for _, q in parts]
        results = [g for j, g in enumerate(results) if j not in undone] + redo
    failed: list[dict[str, Any]] = []
    again: list[tuple[SubBox, Any]] = []
    for r, got in zip(todo, results, strict=True):
        if got is not None and got["certified"]:
            done.append(got)
        else:
            failed.append(got or {"box": r["box"], "reason": "worker failed"})
            again += [(h, r.get("start")) for h in refine([SubBox.of(r["box"])])]
    more, lost, pending, spent = _generations(
        study,
        again,
        certify,
        _certified,
        controller,
        c_grid,
        pieces,
        budget,
        run_tasks,
        run,
        "box certificates (halves of failed leaves)",
    )
    return done + more, failed + lost, pending, rechecked, spent


def box_bound(
    study: Any,
    *,
    controller: str = "mrac_smc",
    max_boxes: int = MAX_BOXES,
    c_grid: tuple[float, ...] | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    certify: Any = None,
    probe: bool = True,
    tighten: int = TIGHTEN,
    runner: Any = None,
    warm: bool = True,
    target: float | None = None,
) -> BoxCertificate:
    """Certified bound on the worst-case peak of *controller* over the study's uncertainty box.

    Returns a :class:`~workbench.worstcase.certify.certificate.BoxCertificate`; ``bound`` is
    None unless every leaf is certified and the leaves cover the box. At most *max_boxes*
    sub-boxes are tried (breadth first, each generation in parallel through
    :func:`workbench.runtime.executors.run_tasks`). *certify* replaces the certificate of one
    sub-box (a picklable function of ``(study, ranges, controller, c_grid)``; default
    :func:`certify_sub_box`). Every cell is certified at the factor ``c`` of *c_grid* (its
    last); by default the one of :func:`~workbench.worstcase.certify.box.factor.box_factor`,
    reported as ``factor``, and where the cover does not close at it (with at least the default
    budget), the cover at ``c = 1`` (``factor`` then says why). With *probe*, the box is first
    cut into ``2**depth`` equal cells, *depth* from :func:`initial_depth` (at most the budget
    allows), so that the sizes that cannot close are not certified in vain, and at least the
    depth whose cells leave *tighten* of the budget to the tightening (measured on the paper's
    redesign, +-20 % box, budget 64: where 16 cells close at the centre, starting from them ends
    at 0.013300 with 39 leaves, from 32 cells at 0.012696 with 48); and the cells skip the
    piecewise storage when it does not tighten the float search on the probe of their size
    (:func:`pieces_help`, reported as ``storage_pieces``). Once the box is covered, at most
    *tighten* more sub-boxes (within *max_boxes*) split the worst leaves
    (:func:`~workbench.worstcase.certify.box.tighten.tighten_worst`); ``cover_bound`` is the
    bound before that. *runner* replaces
    :func:`workbench.runtime.executors.run_tasks` (same signature and result), e.g. with
    :func:`workbench.design.journal.run_tasks`, which resumes a killed design. *target*: once
    :data:`~workbench.worstcase.certify.box.tighten.TIGHTEN` halves have been tried, the
    tightening stops as soon as the largest leaf is at most this bound (:func:`tighten_worst`;
    ``workbench design`` asks for its found worst peak over
    :data:`~workbench.design.robust.GAP`). With *warm* (and the affine storage) each cell's
    float search starts from the probe's fixed-point weights and each half's from its parent's
    (:func:`~workbench.worstcase.certify.box.subbox.warm_certificate`, the full search where
    that gives no certificate): only the proposals change, every leaf passes the same validated
    re-check.

    **Screened cover** (*warm*, the affine storage, a warm start from the probe and the default
    *certify*): the cover and the tightening are both decided by the float search alone
    (:func:`~workbench.worstcase.certify.box.subbox.screen_sub_box`), so no re-check is spent on
    a cell that is split later, and then the final leaves are certified in one batch from their
    screens' proposals (:func:`certify_leaves`: the validated re-check of each, the float search
    not repeated). Every leaf of the result is certified, as before; ``certificates`` counts the
    cells screened (the budget) plus any certificate of the halves of a leaf that failed its
    re-check, and ``cover_bound`` is None (the cover itself was never certified as a whole).
    """
    from workbench.runtime.executors import run_tasks as default_runner

    run_tasks = runner or default_runner
    run = {"executor": executor, "scheduler": scheduler, "workers": workers, "quiet": quiet}

    t0 = time.perf_counter()
    whole = SubBox.of(study.uncertainty.model_dump())
    total = whole.volume()
    if c_grid is None:  # the c of the lowest largest floor over the box's plants
        factor = box_factor(study, whole, controller)
        options: dict[str, Any] = {
            "controller": controller, "max_boxes": max_boxes, "executor": executor,
            "scheduler": scheduler, "workers": workers, "quiet": quiet, "certify": certify,
            "probe": probe, "tighten": tighten, "runner": runner, "warm": warm,
            "target": target,
        }  # fmt: skip
        got = replace(box_bound(study, c_grid=(float(factor["c"]),), **options), factor=factor)
        if got.certified or float(factor["c"]) == DEFAULT_C or max_boxes < MAX_BOXES:
            return got
        # a factor whose cells do not all close (measured: c = 0.96 on the paper redesign with
        # a budget of 128, whose 64 first cells span the whole damping range) falls back to
        # the default, as the box was covered before the factor was chosen; not below the
        # default budget, where the cover at c = 1 would mostly run out of budget as well (a
        # budget of 1 in the tests: twice the time for a second cover that fails)
        again = box_bound(study, c_grid=(DEFAULT_C,), **options)
        why = (
            f"the default: at c = {factor['c']} (the lowest largest floor, "
            f"{factor['largest_floor']:.6g}) the cover did not close ({got.reason})"
        )
        fallback = {**factor, "c": DEFAULT_C, "tried": factor["c"], "chosen_by": why}
        return replace(again, factor=fallback, wall_s=time.perf_counter() - t0)
    depth = 0
    probes: list[dict[str, Any]] = []
    if probe:
        depth, probes = initial_depth(
            study,
            whole,
            controller,
            c_grid[-1],
            max_depth=max(0, int(max_boxes).bit_length() - 1),
            at_least=max(0, int(max(1, max_boxes - tighten)).bit_length() - 1),
        )
        if not quiet:
            print(f"[box certificates] starting from {2**depth} cells", file=sys.stderr, flush=True)
    pieces = True
    start = None
    closing = [p for p in probes if p["closes"] and p["depth"] == depth]
    if closing:  # the cells' size: do the piecewise storage's extra LMIs pay there?
        pieces = pieces_help(study, SubBox.of(closing[-1]["box"]), controller, c_grid[-1])
        if not pieces and warm:  # the cells' warm start: the probe's fixed-point weights
            start = closing[-1].get("weights") or float_weights(
                study, SubBox.of(closing[-1]["box"]), controller, c_grid[-1]
            )
    screened = warm and not pieces and certify is None and start is not None
    cells = [whole]
    for _ in range(depth):
        cells = refine(cells)
    leaves, failed, pending, spent = _generations(
        study,
        [(b, start) for b in cells],
        screen_sub_box if screened else (certify or certify_sub_box),
        _closed if screened else _certified,
        controller,
        c_grid,
        pieces,
        max_boxes,
        run_tasks,
        run,
        "box screens" if screened else "box certificates",
    )
    cover_bound = None
    if not pending and not screened:
        cover_bound = max((r["bound"] for r in leaves), default=None)
    tightening = 0
    if not pending and tighten > 0:
        extra, leaves = tighten_worst(
            study,
            leaves,
            controller,
            c_grid,
            pieces,
            min(tighten, max_boxes - spent),
            certify,
            run,
            runner,
            start,
            warm,
            prove=not screened,
            target=target,
            first=TIGHTEN,
        )
        spent += extra
        tightening = extra
    if screened and not pending:
        leaves, lost, pending, _rechecked, extra = certify_leaves(
            study, leaves, controller, c_grid, pieces, max_boxes, run_tasks, run
        )
        failed += lost
        spent += extra
    elif screened:  # the screens did not cover the box: no leaf is certified, none is kept
        pending += [(SubBox.of(r["box"]), start) for r in leaves]
        leaves = []
    covered = (
        sum((SubBox.of(r["box"]).volume() for r in leaves), Fraction(0)) / total
        if total
        else Fraction(1)
    )
    complete = not pending and tiles([SubBox.of(r["box"]) for r in leaves], whole)
    worst = max(leaves, key=lambda r: r["bound"]) if leaves else None
    bound = worst["bound"] if complete and worst is not None else None
    reason = None
    if not complete:
        last = failed[-1]["reason"] if failed else "no certificate computed"
        reason = (
            f"{len(pending)} sub-boxes left uncertified after {spent} certificates "
            f"(budget {max_boxes}); certified fraction of the box {float(covered):.3f}; "
            f"last failure: {last}"
        )
    return BoxCertificate(
        certified=bound is not None,
        bound=bound,
        method=METHOD,
        argument=(
            "every plant of a sub-box = its centre plant + a bounded input w = da'x_p + db(u+d) "
            "on the acceleration row (|da|, |db| bounded exactly at the corners: omega^2, "
            "zeta omega and b are monotone in the scales); the excursion fixed point closed "
            "with that fourth input and re-checked in exact/ball arithmetic bounds sup|y| for "
            "all of them; the leaves cover the box"
        ),
        covered_fraction=float(covered),
        certificates=spent,
        tightening_certificates=tightening,
        cover_bound=cover_bound,
        initial_depth=depth,
        storage_pieces=pieces,
        probes=probes,
        leaves=leaves,
        failed=failed,
        worst_box=None if worst is None else worst["box"],
        factor={"c": c_grid[-1], "chosen_by": "given"},
        reason=reason,
        wall_s=time.perf_counter() - t0,
    )
