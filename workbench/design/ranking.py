"""How ``workbench design`` ranks its candidates: by the certified bound wherever it matters.

:func:`rank_by_bound` certifies the input design and every feasible candidate that can still
have the smallest certified bound, in increasing order of found peak, and discards the others
soundly (a found peak is a lower bound on a design's true worst peak, which every certified
bound of it is at least). :func:`certify_into` runs one batch of certificates through the
design's executors (:func:`workbench.design.journal.run_tasks`, so a killed design resumes
them) and :func:`store_certificate` writes one into its candidate's record.
"""

from __future__ import annotations

import math
from typing import Any

from workbench.design.evaluate import certify_task
from workbench.design.journal import run_tasks
from workbench.design.search import Mode
from workbench.study.model import Study

__all__ = ["RANK_BATCH", "RANK_MAX", "certify_into", "rank_by_bound", "store_certificate"]

RANK_BATCH = 2  # candidate certificates per batch of the ranking (one per default worker)
RANK_MAX = 12  # at most this many candidate certificates (the input design's comes on top)


def certify_into(
    study: Study,
    items: list[tuple[dict[str, Any], dict[str, float] | None, bool]],
    opts: dict[str, Any],
    label: str,
) -> None:
    """Certify each ``(record, values, search)`` in one batch (``values`` None: the input
    design); store ``bound``/``bound_details``, and a larger found peak when searched."""
    tasks = [(study, values, s_) for _, values, s_ in items]
    certs = run_tasks(certify_task, tasks, label=label, **opts).finished()
    for (rec, _, _), got in zip(items, certs, strict=True):
        store_certificate(rec, got)


def store_certificate(rec: dict[str, Any], got: dict[str, Any]) -> None:
    """Store :func:`certify_task`'s result *got* in the candidate record *rec*: its bound and
    certificate, and its found peak where the search found a larger one."""
    rec["bound"], rec["bound_details"] = got["certificate"]["bound"], got["certificate"]
    if got["found"] is not None and got["found"] >= rec["found"]:
        rec["found"], rec["found_method"] = got["found"], got["found_method"]


def rank_by_bound(
    study: Study,
    paper: dict[str, Any],
    final: list[dict[str, Any]],
    feasible: list[dict[str, Any]],
    mode: Mode,
    opts: dict[str, Any],
    certify_paper: bool = True,
) -> dict[str, Any]:
    """Certify the input design and every feasible candidate that can still have the smallest
    certified bound, so that the design is ranked by the certified bound wherever it matters.
    (The input design's bound ranks nothing; without *certify_paper* it is left to the caller.)

    Soundness of the discard: a candidate's found peak is the peak of one admissible signal, a
    lower bound on its true worst peak, which every certified bound of it is at least. A
    candidate whose found peak exceeds the best certified bound so far is therefore certainly
    worse than that design, and is not certified (a Pareto point among them keeps its found
    peak, with ``bound`` None and that reason). The others, the Pareto points and every other
    feasible candidate alike, are certified in increasing order of their found peak (the cheap
    estimate), :data:`RANK_BATCH` at a time, until none is left or :data:`RANK_MAX` candidate
    certificates are spent (a fixed count, so that the result does not depend on the
    machine's speed); those left then are reported as ``unranked``. With the ``control_rms``
    objective the Pareto points are certified as they are, without a discard.

    Returns ``extra`` (the candidates tried that are not Pareto points) and ``summary`` (the
    counts: ``tried``, ``certified``, ``extra_certified`` beyond the Pareto points,
    ``discarded``, ``unranked``, ``best_bound``).
    """
    summary: dict[str, Any] = {
        "by": "certified bound, wherever a candidate's found peak does not exceed the best "
        "certified bound (a found peak is a lower bound on the candidate's true worst peak)",
        "tried": 0,
        "certified": 0,
        "extra_certified": 0,
        "discarded": 0,
        "unranked": 0,
        "budget": RANK_MAX,
    }
    if mode.objective != "certified_peak":
        first = [(paper, None, True)] if certify_paper else []
        certify_into(
            study,
            [*first, *[(r, r["parameters"], False) for r in final]],
            opts,
            "design certificates",
        )
        summary.update(
            by="not used: the objective is control RMS",
            tried=len(final),
            certified=sum(1 for r in final if r["bound"] is not None),
        )
        return {"extra": [], "summary": summary}
    seen: list[dict[str, float]] = []
    left: list[dict[str, Any]] = []
    for r in sorted([*final, *feasible], key=lambda r: float(r["found"])):
        if r["parameters"] not in seen:
            seen.append(r["parameters"])
            left.append(r)
    done: list[dict[str, Any]] = []

    def best_bound() -> float:
        return min((float(r["bound"]) for r in done if r["bound"] is not None), default=math.inf)

    def drop(limit: float) -> None:
        nonlocal left
        for r in left:
            if float(r["found"]) > limit:
                r["bound"] = None
                r["bound_details"] = {
                    "bound": None,
                    "certified": False,
                    "reason": f"not certified: its found peak {float(r['found']):.6g} exceeds "
                    f"the certified bound {limit:.6g} of another candidate, so it cannot be "
                    "the best",
                }
                summary["discarded"] += 1
        left = [r for r in left if float(r["found"]) <= limit]

    items: list[tuple[dict[str, Any], dict[str, float] | None, bool]] = (
        [(paper, None, True)] if certify_paper else []
    )
    while True:
        drop(best_bound())
        room = max(0, RANK_MAX - len(done))
        batch = left[: min(RANK_BATCH, room)]
        if not batch and not items:
            break
        left = left[len(batch) :]
        items += [(r, r["parameters"], False) for r in batch]
        certify_into(study, items, opts, "design certificates")
        done += batch
        items = []
        if not batch:
            break
    drop(best_bound())
    for r in left:
        r["bound"] = None
        r["bound_details"] = {
            "bound": None,
            "certified": False,
            "reason": f"not certified: the design's budget of {RANK_MAX} candidate "
            "certificates was spent on candidates with smaller found peaks",
        }
    summary["unranked"] = len(left)
    summary["tried"] = len(done)
    summary["certified"] = sum(1 for r in done if r["bound"] is not None)
    summary["extra_certified"] = sum(1 for r in done if r not in final and r["bound"] is not None)
    limit = best_bound()
    summary["best_bound"] = None if limit == math.inf else limit
    return {"extra": [r for r in done if r not in final], "summary": summary}
