"""The report's proof and worst-case sections, drawn from the ``prove`` and ``worstcase`` steps."""

from __future__ import annotations

from typing import Any

from workbench.report import figures
from workbench.report.fmt import num, outcome, text
from workbench.report.saved import SavedRun

#: Columns of the worst-case table: (key in a study entry, header).
WORST_COLUMNS = (
    ("controller", "controller"),
    ("objective", "objective"),
    ("plant", "plant"),
    ("method", "method"),
    ("dbar", "dbar (V)"),
    ("found", "found"),
    ("bound", "bound"),
    ("simulations", "simulations"),
    ("wall_s", "wall (s)"),
)


def _figure(run: SavedRun, step: str, module: str, alt: str, caption: str, **kw: Any) -> Any:
    saved = run.first(step)
    entry = run.manifest["steps"].get(step, {})
    return figures.figure(
        run.paths,
        module=module,
        step=step,
        result=None if saved is None else saved.result,
        digest=entry.get("digest", ""),
        alt=alt,
        caption=caption,
        **kw,
    )


def proofs(run: SavedRun) -> dict[str, Any]:
    """Context of the proofs section: every claim with verdict, margin, method, evidence."""
    step = run.first("prove")
    if step is None or not step.ok:
        return {"available": False, "step": step}
    claims = []
    for c in step.data.get("claims") or []:
        claims.append(
            {
                "id": str(c.get("id", "")),
                "equation": text(c.get("equation")),
                "statement": text(c.get("statement")),
                "verdict": str(c.get("verdict", "")),
                "outcome": outcome(c.get("verdict")),
                "margin": num(c.get("margin")),
                "method": text(c.get("method")),
                "evidence": text(c.get("evidence")),
            }
        )
    return {
        "available": True,
        "claims": claims,
        "figure": _figure(
            run,
            "prove",
            "spr_region",
            "Region of the design parameters where the SPR condition holds",
            "Where the KYP/SPR condition holds, and the paper's design point.",
            names=("spr_region_figure", *figures.DRAW_NAMES),
        ),
    }


def proof_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary rows: one per claim of ``workbench prove``."""
    step = run.first("prove")
    if step is None or not step.ok:
        reason = step.message if step is not None else "no proof step in this run"
        return [
            {
                "claim": "The stability proof's conditions (eqs 14-31)",
                "where": "Section III",
                "outcome": "not available",
                "evidence": reason,
                "anchor": "proofs",
            }
        ]
    rows = []
    for c in step.data.get("claims") or []:
        rows.append(
            {
                "claim": f"{c.get('id')}: {text(c.get('statement'))}",
                "where": text(c.get("equation")) or "Section III",
                "outcome": outcome(c.get("verdict")),
                "evidence": f"margin {num(c.get('margin'))}; {text(c.get('evidence'))}",
                "anchor": f"claim-{c.get('id')}",
            }
        )
    return rows


def _entries(data: dict[str, Any]) -> list[dict[str, Any]]:
    """The individual searches of a worst-case result, whatever its nesting."""
    for key in ("studies", "searches", "runs", "results", "cases"):
        value = data.get(key)
        if isinstance(value, list) and all(isinstance(v, dict) for v in value):
            return value
        if isinstance(value, dict) and all(isinstance(v, dict) for v in value.values()):
            return [{"name": k, **v} for k, v in value.items()]
    return [data] if "found" in data else []


def worstcase(run: SavedRun) -> dict[str, Any]:
    """Context of the worst-case section: found vs bound per search, findings, the figure."""
    step = run.first("worstcase")
    if step is None or not step.ok:
        return {"available": False, "step": step}
    data = step.data
    rows = []
    for e in _entries(data):
        found, bound = e.get("found"), e.get("bound")
        share = (
            f"{100 * found / bound:.2f} %"
            if isinstance(found, int | float) and isinstance(bound, int | float) and bound
            else "\u2014"
        )
        cells = [num(e.get(k)) for k, _ in WORST_COLUMNS]
        rows.append({"name": str(e.get("name", "")), "cells": cells, "share": share})
    findings = []
    for key in ("findings", "conclusions", "answers"):
        value = data.get(key)
        if isinstance(value, list):
            findings += [text(v) for v in value]
        elif isinstance(value, dict):
            findings += [f"{k}: {text(v)}" for k, v in value.items()]
    return {
        "available": True,
        "headers": [h for _, h in WORST_COLUMNS],
        "rows": rows,
        "findings": findings,
        "figure": _figure(
            run,
            "worstcase",
            "worstcase",
            "Worst disturbance found and the response it causes",
            "Worst-case disturbances and responses.",
            names=("worstcase_figure", *figures.DRAW_NAMES),
        ),
    }


def worstcase_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary rows for verdicts the worst-case studies state (``claims`` or ``verdicts``)."""
    step = run.first("worstcase")
    if step is None or not step.ok:
        return []
    rows = []
    verdicts = step.data.get("claims") or step.data.get("verdicts") or []
    if isinstance(verdicts, dict):
        verdicts = [
            {"id": k, **(v if isinstance(v, dict) else {"verdict": v})} for k, v in verdicts.items()
        ]
    for v in verdicts:
        if not isinstance(v, dict):
            continue
        rows.append(
            {
                "claim": text(v.get("statement") or v.get("claim") or v.get("id")),
                "where": text(v.get("equation")) or "Section IV",
                "outcome": outcome(v.get("verdict")),
                "evidence": text(v.get("evidence") or v.get("reason")),
                "anchor": "worstcase",
            }
        )
    return rows


def discrepancy_rows(run: SavedRun) -> list[dict[str, Any]]:
    """Every discrepancy with the printed paper the steps report, plus failed proof claims.

    A step reports them as ``data["discrepancies"]``: a list of dicts with (at least) the
    equation or table (``equation``/``where``) and what was found (``found``/``statement``).
    """
    rows: list[dict[str, Any]] = []
    seen: set[tuple[str, str]] = set()

    def add(where: str, printed: str, found: str, source: str) -> None:
        key = (where, found)
        if key not in seen:
            seen.add(key)
            rows.append({"where": where, "printed": printed, "found": found, "source": source})

    for step in run.steps:
        for d in step.data.get("discrepancies") or []:
            if isinstance(d, dict):
                add(
                    text(d.get("equation") or d.get("where") or d.get("table")),
                    text(d.get("printed") or d.get("paper")),
                    text(d.get("found") or d.get("statement") or d.get("detail")),
                    step.title,
                )
            else:
                add("", "", text(d), step.title)
    modes = run.first("modes")
    if modes is not None and modes.ok:
        for r in modes.data.get("table3_inconsistencies") or []:
            add(
                "Table III",
                f"{r.get('column')} mode {r.get('mode')}: {num(r.get('printed_rad_s'))} rad/s "
                f"and {num(r.get('printed_hz'))} Hz",
                f"{num(r.get('printed_rad_s'))} rad/s is {num(r.get('rad_s_as_hz'))} Hz: the two "
                "printed columns disagree",
                modes.title,
            )
    prove = run.first("prove")
    if prove is not None and prove.ok:
        for c in prove.data.get("claims") or []:
            if str(c.get("verdict")) == "fails":
                add(
                    text(c.get("equation")),
                    text(c.get("statement")),
                    f"{c.get('id')} fails: {text(c.get('evidence'))}",
                    prove.title,
                )
    return rows
