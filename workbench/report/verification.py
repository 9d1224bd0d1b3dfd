"""The report's proof and worst-case sections, drawn from the ``prove`` and ``worstcase`` steps."""

from __future__ import annotations

from typing import Any

from workbench.report import figures
from workbench.report.fmt import brief, equation, num, outcome, pct, text
from workbench.report.modal import table3_claims
from workbench.report.saved import SavedRun, SavedStep
from workbench.report.scenarios import scenario_claims
from workbench.verify.claim import Claim
from workbench.worstcase.record import WorstCase

#: Which step a summary row's anchor comes from, for the discrepancies table.
SOURCES = {
    "modal": "Modal analysis",
    "worstcase": "Worst-case studies",
    "worstcase-bounds": "Certified worst-case bounds",
}
SEARCH_HEADERS = (
    "controller",
    "objective",
    "plant",
    "method",
    "dbar (V)",
    "found",
    "bound",
    "found / bound",
    "simulations",
    "search (s)",
    "re-simulation rel. diff",
)


def _figure(run: SavedRun, step: str, alt: str, caption: str) -> Any:
    saved = run.first(step)
    entry = run.manifest["steps"].get(step, {})
    return figures.for_result(
        run.paths,
        step=step,
        result=None if saved is None else saved.result,
        digest=entry.get("digest", ""),
        alt=alt,
        caption=caption,
    )


def _claims(step: SavedStep) -> list[Claim]:
    """The claims of a saved ``prove`` step, as records."""
    return [Claim.from_dict(c) for c in step.data.get("claims") or []]


def proofs(run: SavedRun) -> dict[str, Any]:
    """Context of the proofs section: every claim with verdict, margin, method, evidence."""
    step = run.first("prove")
    if step is None or not step.ok:
        return {"available": False, "step": step}
    claims = [
        {
            "id": c.id,
            "equation": equation(c.equation),
            "statement": c.statement,
            "verdict": c.verdict,
            "outcome": outcome(c.verdict),
            "margin": num(c.margin),
            "method": c.method,
            "evidence": brief(c.evidence),
        }
        for c in _claims(step)
    ]
    return {
        "available": True,
        "claims": claims,
        "counts": step.data.get("summary") or {},
        "figure": _figure(
            run,
            "prove",
            "Region of the design parameters where the SPR condition holds",
            "Where W_m(s)(s + p0) is SPR in the plane of the reference model's damping and "
            "frequency, and the paper's design point.",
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
    return [
        {
            "claim": f"{c.id}: {c.statement}",
            "where": equation(c.equation) or "Section III",
            "outcome": outcome(c.verdict),
            "evidence": f"margin {num(c.margin)}; {brief(c.evidence, 300)}",
            "anchor": f"claim-{c.id}",
        }
        for c in _claims(step)
    ]


def worstcase_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary rows: the compensator under the worst case found, and certified."""
    return _studies_claims(run) + bound_claims(run)


def _studies_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary row: does the compensator still help under the worst-case disturbance?"""
    step = run.first("worstcase")
    if step is None:
        return []
    claim = (
        "The sliding-mode compensator improves robustness to bounded disturbances "
        "(Section IV), also under the worst-case disturbance"
    )
    if not step.ok:
        return [
            {
                "claim": claim,
                "where": "Section IV, eq 35",
                "outcome": "not available",
                "evidence": step.message or step.status,
                "anchor": "worstcase",
            }
        ]
    cross = step.data.get("cross") or {}
    own, other = cross.get("smc_helps_against_own_worst"), cross.get("smc_helps_against_mrac_worst")
    if own is None or other is None:
        return []
    peaks = cross.get("peaks") or {}
    evidence = "; ".join(
        f"worst signal for {sig.removesuffix('_signal')}: peak {num(p.get('mrac'), 4)} without "
        f"SMC, {num(p.get('mrac_smc'), 4)} with"
        for sig, p in peaks.items()
        if isinstance(p, dict)
    )
    return [
        {
            "claim": claim,
            "where": "Section IV, eq 35",
            "outcome": "reproduced" if own and other else "contradicted",
            "evidence": f"{evidence} (eta = {num(cross.get('eta'))}, dbar = "
            f"{num(step.data.get('dbar'))})",
            "anchor": "worstcase",
        }
    ]


def bound_claims(run: SavedRun) -> list[dict[str, Any]]:
    """Summary row: is "the compensator lowers the worst case" certified?"""
    step = run.first(BOUNDS_STEP)
    if step is None or not step.ok:
        return []
    claim = step.data.get("claim") or {}
    found, bound = claim.get("found_mrac"), claim.get("bound_mrac_smc")
    evidence = (
        f"certified bound of mrac_smc {num(bound, 5)} against the worst case found for mrac "
        f"{num(found, 5)}"
        if bound is not None
        else f"{text(claim.get('reason'))}; worst case found for mrac {num(found, 5)}"
    )
    return [
        {
            "claim": "The sliding-mode compensator lowers the worst case (certified: the bound "
            "of mrac_smc is below a worst case mrac reaches)",
            "where": "Section IV, eq 35",
            "outcome": "reproduced" if claim.get("certified") else "inconclusive",
            "evidence": evidence,
            "anchor": "worstcase-bounds",
        }
    ]


def _search(run: SavedRun, step: SavedStep) -> dict[str, Any]:
    """One row of the searches table (just the step, shown with its status, when unreadable)."""
    try:
        wc = WorstCase.from_dict(step.data) if step.ok else None
    except ValueError:
        wc = None
    if wc is None:
        return {"step": step, "title": step.title}
    share = wc.fraction_of_bound
    return {
        "step": step,
        "name": step.name,
        "title": step.title,
        "cells": [
            wc.controller,
            wc.objective,
            wc.plant,
            wc.method,
            num(wc.dbar),
            num(wc.found),
            num(wc.bound),
            "\u2014" if share is None else f"{100 * share:.3f} %",
            num(wc.simulations),
            num(wc.wall_s, 3),
            num(wc.resimulation_rel_diff, 2),
        ],
        "figure": _figure(
            run,
            step.name,
            f"Worst disturbance found for {wc.controller} and the response",
            f"{wc.controller}: the worst disturbance found (|d| <= {num(wc.dbar)}) "
            f"and the {wc.objective} response it causes"
            + ("" if wc.bound is None else ", with the analytic worst signal"),
        ),
    }


BOUNDS_STEP = "worstcase-bounds"
BOUNDS_HEADERS = ("controller", "found", "certified bound", "found / bound", "method", "why none")


def bounds(run: SavedRun) -> dict[str, Any] | None:
    """Context of the certified brackets: one row per controller, the claim, two figures."""
    step = run.first(BOUNDS_STEP)
    if step is None:
        return None
    if not step.ok:
        return {"step": step, "available": False}
    d = step.data
    rows = []
    from workbench.control.loop import CONTROLLERS

    saved = d.get("controllers") or {}
    order = [c for c in CONTROLLERS if c in saved] + [c for c in saved if c not in CONTROLLERS]
    for name in order:  # saved JSON has sorted keys: back to the controllers' own order
        r = saved[name]
        share = r.get("fraction_of_bound")
        rows.append(
            [
                name,
                num(r.get("found"), 5),
                num(r.get("bound"), 5) if r.get("bound") is not None else "none",
                "\u2014" if share is None else f"{100 * share:.2f} %",
                str(r.get("method", "")) if r.get("bound") is not None else "\u2014",
                "" if r.get("bound") is not None else text(r.get("reason")),
            ]
        )
    entry = run.manifest["steps"].get(BOUNDS_STEP, {})
    digest = entry.get("digest", "")

    def draw(name: str, alt: str, caption: str) -> Any:
        return figures.named(
            run.paths,
            module="bounds",
            name=name,
            step=BOUNDS_STEP,
            result=step.result,
            digest=digest,
            alt=alt,
            caption=caption,
        )

    claim = d.get("claim") or {}
    return {
        "available": True,
        "headers": BOUNDS_HEADERS,
        "rows": rows,
        "claim": claim,
        "claim_outcome": "certified" if claim.get("certified") else "not certified",
        "dbar": num(d.get("dbar")),
        "horizon": num(d.get("horizon_s")),
        "bracket": draw(
            "bracket_figure",
            "Worst case found and certified bound per controller",
            "Each controller's worst peak found by a short gradient search (dot) and its certified "
            "upper bound (bar end), with the method that proved it.",
        ),
        "region": draw(
            "region_figure",
            "Certified bound against dbar",
            "The certified bound on the peak against the disturbance bound dbar; crosses mark "
            "where no bound is certified.",
        ),
    }


def worstcase(run: SavedRun) -> dict[str, Any]:
    """Context of the worst-case section: each search against its bound, and the studies."""
    studies = run.first("worstcase")
    searches = [s for s in run.group("worstcase") if s.name not in ("worstcase", BOUNDS_STEP)]
    out: dict[str, Any] = {
        "studies_step": studies,
        "searches": [_search(run, s) for s in searches],
        "headers": SEARCH_HEADERS,
        "bounds": bounds(run),
    }
    if studies is None or not studies.ok:
        out["studies"] = None
        return out
    d = studies.data
    cross = d.get("cross") or {}
    plants = d.get("plants") or {}
    drift = d.get("drift") or {}
    out["studies"] = {
        "cross": [
            {
                "signal": sig.removesuffix("_signal"),
                "mrac": num(p.get("mrac"), 4),
                "mrac_smc": num(p.get("mrac_smc"), 4),
            }
            for sig, p in (cross.get("peaks") or {}).items()
            if isinstance(p, dict)
        ],
        "etas": [
            {
                "eta": num(e.get("eta")),
                "mrac_worst": num(e.get("mrac_worst"), 4),
                "own_worst": num(e.get("own_worst"), 4),
            }
            for e in cross.get("scenario_etas") or []
            if isinstance(e, dict)
        ],
        "cross_facts": [
            ("eta", num(cross.get("eta"))),
            ("peak reduction by SMC, its own worst case", pct(cross.get("smc_reduction_own"))),
            (
                "peak reduction by SMC, MRAC's worst case",
                pct(cross.get("smc_reduction_mrac_worst")),
            ),
        ],
        "plants": [
            (k.replace("_", " "), text(v) if isinstance(v, dict) else num(v, 4))
            for k, v in plants.items()
        ],
        "drift_facts": [
            ("controller", str(drift.get("controller", ""))),
            ("drift bound", num(drift.get("drift_bound"))),
            ("measured from", str(drift.get("measured_from", ""))),
            ("smallest dbar that drifts beyond the bound", num(drift.get("threshold_dbar"), 4)),
            ("bisection bracket", num(drift.get("bracket"), 4)),
            ("initial distance to theta*", num(drift.get("initial_distance_to_theta_star"), 4)),
        ],
        "drift": [
            {"dbar": num(e.get("dbar"), 4), "drift": num(e.get("drift"), 4)}
            for e in drift.get("evaluations") or []
            if isinstance(e, dict)
        ],
        "dbar": num(d.get("dbar")),
        "horizon": num(d.get("horizon_s")),
    }
    return out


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
                    equation(d.get("equation") or d.get("where") or d.get("table")),
                    text(d.get("printed") or d.get("paper")),
                    text(d.get("found") or d.get("statement") or d.get("detail")),
                    step.title,
                )
            else:
                add("", "", text(d), step.title)
    modes = run.first("modes")  # Table III's own columns do not depend on the parameters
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
    for build in (table3_claims, scenario_claims, worstcase_claims):
        for row in build(run):
            if row["outcome"] == "contradicted":
                anchor = str(row["anchor"])
                source = SOURCES.get(anchor, anchor.replace("scenario-", "Scenario "))
                add(row["where"], row["claim"], row["evidence"], source)
    prove = run.first("prove")
    if prove is not None and prove.ok:
        for c in _claims(prove):
            if c.verdict == "fails":
                add(
                    equation(c.equation),
                    c.statement,
                    f"{c.id} fails (margin {num(c.margin)}): {brief(c.evidence, 400)}",
                    prove.title,
                )
    return rows
