"""The tightening of a box cover: the worst leaves split further once the box is covered.

:func:`tighten_worst` lowers the box's bound (the largest leaf's) by halving its worst leaves
along the axis that carries most of their perturbation bound, screening the halves by the
float search alone and certifying only those it keeps;
:func:`coarsened` undoes the splits whose parent ends below the largest leaf anyway. A leaf is
only ever replaced by halves that tile it, so the leaves stay a cover.
:func:`~workbench.worstcase.certify.box.branch_and_bound.box_bound` covers the box and calls
them.
"""

from __future__ import annotations

from typing import Any

from workbench.worstcase.certify.box.cells import SubBox, split_axis
from workbench.worstcase.certify.box.subbox import certify_sub_box, screen_sub_box

__all__ = ["PARENTS", "SLACK", "TIGHTEN", "coarsened", "tighten_worst"]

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
    prove: bool = True,
    target: float | None = None,
    first: int = 0,
) -> tuple[int, list[dict[str, Any]]]:
    """Lower the box bound (the largest leaf's) by splitting the worst leaves: ``(spent, leaves)``.

    Each round halves the :data:`PARENTS` worst leaves along :func:`split_axis` (by the axis
    that carries most of the leaf's perturbation bound) and runs *screen* on the halves, each
    warm started from its parent's fixed-point weights (else *start*). A leaf is replaced only
    when both its halves close and the larger of their bounds is below its own (they tile it, so
    the cover stays a cover); a leaf whose halves do not lower it is kept and not split again.
    Rounds stop when *budget* halves have been tried, the worst leaf is such a leaf, or (with
    *target*, once the *first* halves have been tried) the worst leaf's bound is at most
    *target*: the gap a caller asks for is reached and further splits would only cost
    certificates (the *first* halves are tried whatever the target, so a target never ends with
    a looser box than the same budget without one would have kept by then).

    With the affine storage and *warm*, *screen* is the float search alone
    (:func:`~workbench.worstcase.certify.box.subbox.screen_sub_box`, no proof, a fraction of a
    certificate's cost), and the halves kept at the end are then certified (*certify*, from the
    same warm start, so its float search is the screen's; re-checked like every leaf). A leaf of
    the cover all of whose kept descendants certify is replaced by them; if one of them does not
    certify, the cover's own certified leaf stays. Otherwise every half is certified as it is
    tried. Each half tried counts as one certificate of *budget*. *runner*: as for
    :func:`~workbench.worstcase.certify.box.branch_and_bound.box_bound`. Without *prove* the
    leaves are returned as the rounds leave them, the screened ones unproven (the caller
    certifies them, :func:`~workbench.worstcase.certify.box.branch_and_bound.certify_leaves`).
    """
    from workbench.runtime.executors import run_tasks as default_runner

    run_tasks = runner or default_runner
    certify = certify or certify_sub_box
    if screen is None:
        screen = screen_sub_box if (warm and not pieces and certify is certify_sub_box) else certify
    spent = 0
    leaves = list(leaves)
    root: dict[int, dict[str, Any]] = {}  # id() of an unproven leaf -> the cover leaf it refines
    above: dict[int, dict[str, Any]] = {}  # id() of a half -> the leaf it was split from
    kept: set[int] = set()  # id() of the leaves whose split did not lower them
    tried: list[Any] = []  # every record stays alive, so no id() above is reused
    while budget - spent >= 2:
        leaves.sort(key=lambda r: -r["bound"])
        reached = target is not None and spent >= first and leaves[0]["bound"] <= target
        if id(leaves[0]) in kept or reached:
            break
        open_ = [r for r in leaves if id(r) not in kept]
        parents = open_[: min(PARENTS, (budget - spent) // 2)]
        halves = [(p, h) for p in parents for h in _halves(p)]
        screened = run_tasks(
            screen,
            [
                (study, h.to_dict(), controller, c_grid, pieces, _start(p, start, warm))
                for p, h in halves
            ],
            label="box bound tightening",
            **run,
        ).finished()
        spent += len(halves)
        tried.extend(screened)
        for j, parent in enumerate(parents):
            pair = screened[2 * j : 2 * j + 2]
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
                    above[id(r)] = parent
                    if not r["certified"]:  # type: ignore[index]
                        root[id(r)] = root.get(id(parent), parent)
            else:
                kept.add(id(parent))
    if not prove:
        return spent, coarsened(leaves, above)
    unproven = [r for r in leaves if not r["certified"]]
    if not unproven:
        return spent, leaves
    got_all = run_tasks(
        certify,
        [(study, r["box"], controller, c_grid, pieces, r.get("start")) for r in unproven],
        label="box bound tightening (certificates)",
        **run,
    ).finished()
    proven = {id(r): got for r, got in zip(unproven, got_all, strict=True)}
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


SLACK = 1e-3  # a split is undone only below the largest leaf by this much (relative)


def coarsened(
    leaves: list[dict[str, Any]], above: dict[int, dict[str, Any]]
) -> list[dict[str, Any]]:
    """*leaves* with every split undone whose parent's bound is below the largest leaf's anyway.

    The box's bound is the largest leaf's, so a split that lowered a leaf that ends below it
    only costs a certificate more. *above* maps ``id()`` of a half to the leaf it was split from;
    each leaf is replaced by its coarsest ancestor whose bound is at most the largest leaf's
    less :data:`SLACK` (an ancestor tiles exactly the leaves below it, so the cover stays a
    cover). A restored ancestor carries the leaves it replaces as ``refines``, so that
    :func:`~workbench.worstcase.certify.box.branch_and_bound.certify_leaves` can certify them
    instead if its own certificate comes out above the other leaves' largest. Decides from the
    screens' floats only: which leaves get certified.
    """
    if not leaves:
        return leaves
    limit = max(r["bound"] for r in leaves) * (1 - SLACK)
    out: list[dict[str, Any]] = []
    below: dict[int, list[dict[str, Any]]] = {}
    tops: dict[int, dict[str, Any]] = {}
    for r in leaves:
        top, a = r, above.get(id(r))
        while a is not None:
            if a["bound"] <= limit:
                top = a
            a = above.get(id(a))
        if top is r:
            out.append(r)
        else:
            tops[id(top)] = top
            below.setdefault(id(top), []).append(r)
    return out + [{**top, "refines": below[k]} for k, top in tops.items()]
