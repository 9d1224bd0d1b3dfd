"""Branch and bound over an uncertainty box: the driver of the sub-box certificates.

:func:`box_bound` covers the study's box with sub-boxes that
:mod:`workbench.worstcase.certify.box.subbox` certifies one at a time (the argument is written
there), splitting those that do not close, then splits the worst leaves further
(:func:`tighten_worst`). The box's bound is the largest leaf's, and only when every leaf is
certified and the leaves are checked exactly to tile the box.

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
from fractions import Fraction
from typing import Any

from workbench.worstcase.certify.box.subbox import (
    METHOD,
    SubBox,
    certify_sub_box,
    float_weights,
    initial_depth,
    pieces_help,
    refine,
    split_axis,
    tiles,
)
from workbench.worstcase.certify.certificate import BoxCertificate

__all__ = ["MAX_BOXES", "TIGHTEN", "box_bound", "tighten_worst"]

MAX_BOXES = 64
TIGHTEN = 32  # halves tried splitting the worst leaves once the box is covered
PARENTS = 4  # leaves split per round of the tightening (their halves run in parallel)


def _halves(leaf: dict[str, Any]) -> tuple[SubBox, SubBox]:
    """*leaf*'s box halved along :func:`split_axis` of its own contributions."""
    box = SubBox.of(leaf["box"])
    return box.split(split_axis(box, leaf.get("contributions")))


def _start(parent: dict[str, Any], start: Any, warm: bool) -> Any:
    """The warm start of *parent*'s halves: its fixed-point weights, else *start* (None: cold)."""
    return (parent.get("weights") or start) if warm else None


def tighten_worst(
    study: Any,
    leaves: list[dict[str, Any]],
    controller: str,
    c_grid: tuple[float, ...],
    pieces: bool,
    budget: int,
    certify: Any,
    run: dict[str, Any],
    runner: Any = None,
    start: Any = None,
    warm: bool = True,
    screen: Any = None,
) -> tuple[int, list[dict[str, Any]]]:
    """Lower the box bound (the largest leaf's) by splitting the worst leaves: ``(spent, leaves)``.

    Each round halves the :data:`PARENTS` worst leaves along :func:`split_axis` (by the axis
    that carries most of the leaf's perturbation bound) and runs *screen* on the halves, each
    warm started from its parent's fixed-point weights (else *start*). A leaf is replaced only
    when both its halves close and the larger of their bounds is below its own (they tile it, so
    the cover stays a cover); a leaf whose halves do not lower it is kept and not split again.
    Rounds stop when *budget* halves have been tried or the worst leaf is such a leaf.

    With the affine storage and *warm*, *screen* is the float search alone
    (:func:`~workbench.worstcase.certify.box.subbox.screen_sub_box`, no proof, a fraction of a
    certificate's cost), and the halves kept at the end are then certified (*certify*, from the
    same warm start, so its float search is the screen's; re-checked like every leaf). A leaf of
    the cover all of whose kept descendants certify is replaced by them; if one of them does not
    certify, the cover's own certified leaf stays. Otherwise every half is certified as it is
    tried. Each half tried counts as one certificate of *budget*. *runner*: as for
    :func:`box_bound`.
    """
    from workbench.runtime.executors import run_tasks as default_runner
    from workbench.worstcase.certify.box.subbox import screen_sub_box

    run_tasks = runner or default_runner
    certify = certify or certify_sub_box
    if screen is None:
        screen = screen_sub_box if (warm and not pieces and certify is certify_sub_box) else certify
    spent = 0
    leaves = list(leaves)
    root: dict[int, dict[str, Any]] = {}  # id() of an unproven leaf -> the cover leaf it refines
    kept: set[int] = set()  # id() of the leaves whose split did not lower them
    tried: list[Any] = []  # every record stays alive, so no id() above is reused
    while budget - spent >= 2:
        leaves.sort(key=lambda r: -r["bound"])
        if id(leaves[0]) in kept:
            break
        open_ = [r for r in leaves if id(r) not in kept]
        parents = open_[: min(PARENTS, (budget - spent) // 2)]
        halves = [(p, h) for p in parents for h in _halves(p)]
        batch = run_tasks(
            screen,
            [
                (study, h.to_dict(), controller, c_grid, pieces, _start(p, start, warm))
                for p, h in halves
            ],
            label="box bound tightening",
            **run,
        )
        if batch.interrupted:
            raise KeyboardInterrupt
        spent += len(halves)
        tried.extend(batch.results)
        for j, parent in enumerate(parents):
            pair = batch.results[2 * j : 2 * j + 2]
            if (
                all(r is not None and r["bound"] is not None for r in pair)
                and max(
                    r["bound"]
                    for r in pair  # type: ignore[index]
                )
                < parent["bound"]
            ):
                leaves.remove(parent)
                leaves.extend(pair)  # type: ignore[arg-type]
                for r in pair:
                    if not r["certified"]:  # type: ignore[index]
                        root[id(r)] = root.get(id(parent), parent)
            else:
                kept.add(id(parent))
    unproven = [r for r in leaves if not r["certified"]]
    if not unproven:
        return spent, leaves
    batch = run_tasks(
        certify,
        [(study, r["box"], controller, c_grid, pieces, r.get("start")) for r in unproven],
        label="box bound tightening (certificates)",
        **run,
    )
    if batch.interrupted:
        raise KeyboardInterrupt
    proven = {id(r): got for r, got in zip(unproven, batch.results, strict=True)}
    failed_roots = {id(root[id(r)]) for r in unproven if not (proven[id(r)] or {}).get("certified")}
    out: list[dict[str, Any]] = []
    restored: set[int] = set()
    for r in leaves:
        if r["certified"]:
            out.append(r)
        elif id(root[id(r)]) in failed_roots:
            if id(root[id(r)]) not in restored:  # the cover's own certificate of that region
                restored.add(id(root[id(r)]))
                out.append(root[id(r)])
        else:
            out.append(proven[id(r)])  # type: ignore[arg-type]
    return spent, out


def box_bound(
    study: Any,
    *,
    controller: str = "mrac_smc",
    max_boxes: int = MAX_BOXES,
    c_grid: tuple[float, ...] = (1.0,),
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
    certify: Any = None,
    probe: bool = True,
    tighten: int = TIGHTEN,
    runner: Any = None,
    warm: bool = True,
) -> BoxCertificate:
    """Certified bound on the worst-case peak of *controller* over the study's uncertainty box.

    Returns a :class:`~workbench.worstcase.certify.certificate.BoxCertificate`; ``bound`` is
    None unless every leaf is certified and the leaves cover the box. At most *max_boxes*
    sub-box certificates are computed (breadth first, each generation in parallel through
    :func:`workbench.runtime.executors.run_tasks`). *certify* replaces the certificate of one
    sub-box (a picklable function of ``(study, ranges, controller,
    c_grid)``; default :func:`certify_sub_box`). With *probe*, the box is first cut into
    ``2**depth`` equal cells, *depth* from :func:`initial_depth` (at most the budget allows), so
    that the sizes that cannot close are not certified in vain; and the cells skip the piecewise
    storage when it does not tighten the float search on the probe of their size
    (:func:`pieces_help`, reported as ``storage_pieces``). Once the box is covered, at most
    *tighten* more certificates (within *max_boxes*) split the worst leaves (:func:`tighten_worst`);
    ``cover_bound`` is the bound before that. *runner* replaces
    :func:`workbench.runtime.executors.run_tasks` (same signature and result), e.g. with
    :func:`workbench.design.journal.run_tasks`, which resumes a killed design. With *warm* (and
    the affine storage) each cell's float search starts from the probe's fixed-point weights
    and each half's from its parent's (:func:`~workbench.worstcase.certify.box.subbox.
    warm_certificate`, the full search where that gives no certificate): only the proposals
    change, every leaf passes the same validated re-check.
    """
    from workbench.runtime.executors import run_tasks as default_runner

    run_tasks = runner or default_runner

    t0 = time.perf_counter()
    whole = SubBox.of(study.uncertainty.model_dump())
    total = whole.volume()
    depth = 0
    probes: list[dict[str, Any]] = []
    if probe:
        depth, probes = initial_depth(
            study, whole, controller, c_grid[-1], max_depth=max(0, int(max_boxes).bit_length() - 1)
        )
        if not quiet:
            print(f"[box certificates] starting from {2**depth} cells", file=sys.stderr, flush=True)
    pieces = True
    start = None
    closing = [p for p in probes if p["closes"] and p["depth"] == depth]
    if closing:  # the cells' size: do the piecewise storage's extra LMIs pay there?
        pieces = pieces_help(study, SubBox.of(closing[-1]["box"]), controller, c_grid[-1])
        if not pieces and warm:  # the cells' warm start: the probe's fixed-point weights
            start = float_weights(study, SubBox.of(closing[-1]["box"]), controller, c_grid[-1])
    pending = [whole]
    for _ in range(depth):
        pending = refine(pending)
    leaves: list[dict[str, Any]] = []
    failed: list[dict[str, Any]] = []
    spent = 0
    generation = 0
    while pending and spent < max_boxes:
        batch_boxes = pending[: max_boxes - spent]
        rest = pending[len(batch_boxes) :]
        tasks = [(study, b.to_dict(), controller, c_grid, pieces, start) for b in batch_boxes]
        batch = run_tasks(
            certify or certify_sub_box,
            tasks,
            executor=executor,
            scheduler=scheduler,
            workers=workers,
            label=f"box certificates (generation {generation + 1})",
            quiet=quiet,
        )
        if batch.interrupted:
            raise KeyboardInterrupt
        spent += len(batch_boxes)
        generation += 1
        nxt: list[SubBox] = list(rest)
        for b, r in zip(batch_boxes, batch.results, strict=True):
            if r is not None and r["certified"]:
                leaves.append(r)
            else:
                nxt += refine([b])
                failed.append(r or {"box": b.to_dict(), "reason": "worker failed"})
        pending = nxt
    cover_bound = max((r["bound"] for r in leaves), default=None) if not pending else None
    tightening = 0
    if not pending and tighten > 0:
        run = {"executor": executor, "scheduler": scheduler, "workers": workers, "quiet": quiet}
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
        )
        spent += extra
        tightening = extra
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
        reason=reason,
        wall_s=time.perf_counter() - t0,
    )
