"""Assemble the template context of the report from a saved run, one section at a time.

Each section is built by its own function; a section whose builder raises is shown with the
error instead of its content, so one malformed result never takes the whole report down.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Any

from workbench.report import extras, modal, parameters, redesign, scenarios, verification
from workbench.report.saved import SavedRun

#: Report sections in order: (anchor, title). The table of contents follows this list.
SECTIONS = (
    ("summary", "Summary"),
    ("parameters", "Parameters"),
    ("modal", "Table III: natural frequencies"),
    ("scenarios", "Figs 2-6: the paper's simulations"),
    ("proofs", "The stability proof, claim by claim"),
    ("worstcase", "Worst-case disturbances"),
    ("redesign", "A certified redesign"),
    ("discrepancies", "Discrepancies with the printed paper"),
    ("export", "Symbolic export"),
    ("sweeps", "Sweeps"),
    ("provenance", "Provenance"),
)


def _safe(build: Callable[[], Any]) -> Any:
    try:
        return build()
    except Exception as exc:  # shown in place of the section
        last = traceback.extract_tb(exc.__traceback__)[-1]
        return {
            "error": f"{type(exc).__name__}: {exc} ({last.filename.split('/')[-1]}:{last.lineno})"
        }


#: Summary groups: (title, builder of its rows).
TOPICS = (
    ("Modal analysis (Section II, Table III)", modal.table3_claims),
    ("Simulations (Section V, Figs 2-6)", scenarios.scenario_claims),
    ("Stability proof (Sections III-IV)", verification.proof_claims),
    ("Worst-case disturbances", verification.worstcase_claims),
)


def summary_groups(run: SavedRun) -> list[dict[str, Any]]:
    """Every claim of the paper the run checked, with outcome and evidence, by topic."""
    groups: list[dict[str, Any]] = []
    for title, build in TOPICS:
        got = _safe(lambda b=build: b(run))  # type: ignore[misc]
        if not isinstance(got, list):
            got = [
                {
                    "claim": title,
                    "where": "",
                    "outcome": "not available",
                    "evidence": got.get("error", ""),
                    "anchor": "summary",
                }
            ]
        if got:
            groups.append({"title": title, "rows": got})
    return groups


def _counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    out = {"reproduced": 0, "contradicted": 0, "inconclusive": 0, "not available": 0}
    for r in rows:
        out[r["outcome"]] = out.get(r["outcome"], 0) + 1
    return out


def build_context(run: SavedRun, *, current_hash: str | None = None) -> dict[str, Any]:
    """The whole template context.

    Parameters
    ----------
    run
        The saved run (see :func:`workbench.report.saved.load_run`).
    current_hash
        Hash of the study as loaded now; a mismatch with the run's is flagged in the report.
    """
    groups = summary_groups(run)
    rows = [r for g in groups for r in g["rows"]]
    manifest = run.manifest
    missing = [s for s in run.steps if s.status in ("unavailable", "failed", "corrupt", "not run")]
    return {
        "sections": SECTIONS,
        "study_name": manifest.get("study", ""),
        "title": (manifest.get("study_dump") or {}).get("study", {}).get("title", ""),
        "summary": {"groups": groups, "counts": _counts(rows), "missing": missing},
        "parameters": _safe(lambda: parameters.parameters(manifest)),
        "modal": _safe(lambda: modal.modal(run)),
        "scenarios": _safe(lambda: scenarios.scenarios(run)),
        "scenario_steps": run.group("simulate"),
        "proofs": _safe(lambda: verification.proofs(run)),
        "worstcase": _safe(lambda: verification.worstcase(run)),
        "redesign": _safe(lambda: redesign.redesign(run)),
        "discrepancies": _safe(lambda: verification.discrepancy_rows(run)),
        "export": _safe(lambda: extras.export(run)),
        "sweeps": _safe(lambda: extras.sweeps(run)),
        "steps": extras.steps(run),
        "provenance": _safe(lambda: extras.provenance(run, current_hash)),
    }
