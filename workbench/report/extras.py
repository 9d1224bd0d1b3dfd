"""The report's export, sweep, run-status and provenance sections."""

from __future__ import annotations

import datetime as _dt
import os
import platform
from pathlib import Path
from typing import Any

from workbench.report import figures
from workbench.report.fmt import num, study_path
from workbench.report.saved import SavedRun
from workbench.results.record import git_commit, versions


def export(run: SavedRun) -> list[dict[str, Any]]:
    """One entry per export format: status and the files written (relative to the report)."""
    out = []
    for step in run.group("export"):
        files = []
        for f in step.data.get("files") or []:
            try:
                files.append(str(Path(f).resolve().relative_to(run.paths.root.resolve())))
            except ValueError:
                files.append(str(f))
        out.append(
            {
                "format": step.data.get("format", step.name.removeprefix("export-")),
                "step": step,
                "files": files,
            }
        )
    return out


def _sweep_table(result: Any) -> tuple[list[str], list[list[str]]]:
    """The sweep's own table (:func:`workbench.pipeline.sweeps.table`), cells formatted for the
    report."""
    from workbench.pipeline.sweeps import table

    header, rows = table(result)
    return [str(h) for h in header], [[num(c) for c in row] for row in rows]


def sweeps(run: SavedRun) -> list[dict[str, Any]]:
    """One entry per sweep of the study: a table of its points and its figure."""
    out = []
    for step in run.group("sweep"):
        entry: dict[str, Any] = {"title": step.title, "step": step}
        if step.ok:
            try:
                entry["header"], entry["rows"] = _sweep_table(step.result)
            except Exception as exc:  # a table helper bug must not take the report down
                entry["error"] = f"{type(exc).__name__}: {exc}"
            digest = run.manifest["steps"].get(step.name, {}).get("digest", "")
            entry["figure"] = figures.for_result(
                run.paths,
                step=step.name,
                result=step.result,
                digest=digest,
                alt=f"Metrics over the grid of {step.title}",
                caption=step.title,
            )
        out.append(entry)
    return out


def steps(run: SavedRun) -> list[dict[str, Any]]:
    """The run's steps: status, seconds, and the message of those not computed."""
    rows = []
    for s in run.steps:
        seconds = s.compute_s if s.compute_s is not None else s.wall_s
        rows.append(
            {
                "name": s.name,
                "title": s.title,
                "status": s.status,
                "seconds": num(seconds, 3) if seconds is not None else "",
                "message": s.message,
            }
        )
    return rows


def provenance(run: SavedRun, current_hash: str | None) -> dict[str, Any]:
    """Versions, commit, study hash, dates and machine of the results and of this rendering."""
    per_step = []
    commits, hashes = set(), set()
    computed: dict[str, str] = {}
    for s in run.steps:
        if s.result is None:
            continue
        meta = s.result.meta
        computed = computed or dict(meta.get("versions") or {})
        commits.add(str(meta.get("git_commit")))
        hashes.add(str(meta.get("study_hash")))
        per_step.append(
            {
                "name": s.name,
                "created": str(meta.get("created", "")),
                "commit": str(meta.get("git_commit", "")),
                "study_hash": str(meta.get("study_hash", "")),
                "machine": str(meta.get("machine", "")),
            }
        )
    stored = run.manifest.get("study_hash", "")
    return {
        "study": run.manifest.get("study", ""),
        "study_hash": stored,
        "study_file": study_path((run.manifest.get("study_file") or {}).get("path")),
        "code_version": run.manifest.get("code_version", ""),
        "run_started": run.manifest.get("started", ""),
        "rendered": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "render_commit": git_commit(),
        "machine": f"{platform.node()}: {platform.machine()} {platform.system()} "
        f"{platform.release()}, {os.cpu_count()} cores",
        "versions": sorted((computed or versions()).items()),
        "versions_differ": bool(computed) and computed != versions(),
        "steps": per_step,
        "commits": sorted(commits),
        "stale": current_hash is not None and bool(stored) and current_hash != stored,
        "current_hash": current_hash,
        "mixed_hashes": len(hashes) > 1,
    }
