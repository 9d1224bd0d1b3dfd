"""``workbench run``: every step of a study in order, cached, then the HTML and PDF report.

The steps, in order: modal analysis (as given, and calibrated when the study is not), every
scenario, every proof, the worst-case studies, the symbolic export in each format, and the
sweeps the study lists. Each step calls the command function of the module that owns it and
saves the returned :class:`~workbench.results.Result` under ``reports/<study>/results/<step>/``.
A step whose module is not importable is recorded as *unavailable* and the run goes on; a step
that raises is recorded as *failed* with its message; the report shows both.

A step is not recomputed when its cache key (the study's content hash, the code version, the
step's arguments; see :mod:`workbench.report.store`) is unchanged and its saved files still have
the digest written with them. A saved result that cannot be read or was altered is recomputed
with a :class:`~workbench.errors.WorkbenchWarning`, never used. ``force=True`` recomputes all.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import inspect
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchWarning
from workbench.progress import Progress
from workbench.report import store
from workbench.report.store import ReportPaths
from workbench.results import Result
from workbench.study import Study, with_overrides

EXPORT_FORMATS = ("casadi", "c", "mat", "json")
WORSTCASE_TARGETS = (
    "workbench.worstcase.search:worstcase_studies",
    "workbench.worstcase.studies:worstcase_studies",
)


@dataclass(frozen=True)
class Step:
    """One unit of work of a run.

    Attributes
    ----------
    name
        Folder name under ``results/`` and key in the manifest, e.g. ``simulate-fig2``.
    title
        Human-readable title for progress lines and the report.
    group
        Report section the step feeds: ``modes``, ``simulate``, ``prove``, ``worstcase``,
        ``export`` or ``sweep``.
    targets
        ``"module:function"`` candidates (or the functions themselves), the first importable
        one is called.
    study
        The study passed to the function (a calibrated variant for ``modes-calibrated``).
    args
        Further keyword arguments (JSON-able), e.g. ``{"scenario": "fig2"}``.
    out
        Folder passed as ``out=`` (the export's destination), or None.
    """

    name: str
    title: str
    group: str
    targets: tuple[str | Callable[..., Result], ...]
    study: Study
    args: dict[str, Any] = field(default_factory=dict)
    out: Path | None = None


def plan_steps(study: Study, paths: ReportPaths) -> list[Step]:
    """The steps of ``workbench run`` for *study*, in the order they run."""
    steps = [Step("modes", "Modal analysis", "modes", ("workbench.beam.modes:command",), study)]
    if study.calibration.mode == "as_given":
        calibrated = with_overrides(study, {"calibration.mode": "calibrated"})
        cal = study.calibration
        steps.append(
            Step(
                "modes-calibrated",
                f"Modal analysis, {cal.parameter} calibrated to {cal.target}",
                "modes",
                ("workbench.beam.modes:command",),
                calibrated,
            )
        )
    for name in study.scenarios:
        steps.append(
            Step(
                f"simulate-{name}",
                f"Scenario {name}",
                "simulate",
                ("workbench.simulate:command",),
                study,
                {"scenario": name},
            )
        )
    steps.append(
        Step("prove", "Proof claims", "prove", ("workbench.verify.claims:command",), study)
    )
    steps.append(Step("worstcase", "Worst-case studies", "worstcase", WORSTCASE_TARGETS, study))
    for fmt in EXPORT_FORMATS:
        steps.append(
            Step(
                f"export-{fmt}",
                f"Export ({fmt})",
                "export",
                ("workbench.export:command",),
                study,
                {"fmt": fmt},
                paths.export / fmt,
            )
        )
    for i, sweep in enumerate(study.sweeps):
        steps.append(
            Step(
                f"sweep-{i + 1}",
                f"Sweep of {sweep.param} on {sweep.scenario}",
                "sweep",
                ("workbench.sweep:command",),
                study,
                {
                    "param": [sweep.param],
                    "values": [list(sweep.values)],
                    "scenario": sweep.scenario,
                },
            )
        )
    return steps


def resolve(
    targets: tuple[str | Callable[..., Result], ...],
) -> tuple[Callable[..., Result] | None, str, str]:
    """The first importable ``module:function`` of *targets* (callables are taken as they are).

    Returns
    -------
    (function or None, target, reason)
        *target* names the function (``module:qualname``); *reason* says why no candidate was
        usable (empty when one was).
    """
    reasons = []
    for target in targets:
        if callable(target):
            return target, f"{target.__module__}:{target.__qualname__}", ""
        module_name, func_name = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:  # not landed yet, or needs a part that has not
            reasons.append(f"{module_name}: {exc}")
            continue
        func = getattr(module, func_name, None)
        if callable(func):
            return func, target, ""
        reasons.append(f"{module_name} has no {func_name}()")
    first = targets[0] if targets else "nothing"
    return None, first if isinstance(first, str) else repr(first), "; ".join(reasons)


def call_step(func: Callable[..., Result], step: Step) -> Result:
    """Call *func* with the study and the step's arguments it accepts (keyword-only API)."""
    offered: dict[str, Any] = {"study": step.study, **step.args}
    if step.out is not None:
        offered["out"] = step.out
    params = inspect.signature(func).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        kwargs = offered
    else:
        kwargs = {k: v for k, v in offered.items() if k in params}
    result = func(**kwargs)
    if not isinstance(result, Result):
        raise TypeError(f"{step.name} returned {type(result).__name__}, expected a Result")
    return result


def _outputs_present(step: Step, result: Result) -> bool:
    if step.out is None:
        return True
    files = result.data.get("files", [])
    return step.out.is_dir() and all(Path(f).exists() for f in files if isinstance(f, str))


def _cached(step: Step, paths: ReportPaths, entry: dict[str, Any], key: str) -> Result | None:
    """The saved result of *step* if its key matches and its files are intact, else None."""
    if entry.get("key") != key or entry.get("status") not in ("computed", "cached"):
        return None
    try:
        result = store.load_verified(paths.step(step.name), entry.get("digest"))
    except store.CorruptResult as exc:
        message = f"cached result of step {step.name} is corrupt, recomputing: {exc}"
        warnings.warn(message, WorkbenchWarning, stacklevel=3)
        print(f"workbench: warning: {message}", file=sys.stderr)
        return None
    return result if _outputs_present(step, result) else None


def run_step(step: Step, paths: ReportPaths, entry: dict[str, Any], *, force: bool) -> dict:
    """Run (or reuse) one step and return its manifest entry."""
    func, target, reason = resolve(step.targets)
    base = {"title": step.title, "group": step.group, "target": target, "args": step.args}
    if func is None:
        return {
            **base,
            "status": "unavailable",
            "message": f"not available in this build: {reason}",
        }
    key = store.cache_key(
        step=step.name,
        target=target,
        args=step.args,
        study_hash=step.study.hash,
        code=store.code_version(),
    )
    if not force and _cached(step, paths, entry, key) is not None:
        return {**entry, **base, "status": "cached", "wall_s": 0.0}
    t0 = time.perf_counter()
    try:
        result = call_step(func, step)
        result.save(paths.step(step.name))
    except Exception as exc:  # a step's failure is shown in the report; the run goes on
        return {
            **base,
            "status": "failed",
            "message": f"{type(exc).__name__}: {exc}",
            "wall_s": time.perf_counter() - t0,
        }
    wall = time.perf_counter() - t0
    return {
        **base,
        "status": "computed",
        "key": key,
        "digest": store.digest_folder(paths.step(step.name)),
        "compute_s": wall,
        "wall_s": wall,
        "study_hash": step.study.hash,
        "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def run(
    study: Study,
    *,
    out: str | Path | None = None,
    force: bool = False,
    no_pdf: bool = False,
    steps: list[Step] | None = None,
    quiet: bool = False,
) -> Result:
    """Run every step of *study* (cached), save the results, render HTML and PDF.

    Parameters
    ----------
    study
        The study to run.
    out
        Reports folder (default ``reports``); the report goes to ``<out>/<study name>/``.
    force
        Recompute every step, ignoring the cache.
    no_pdf
        Skip the PDF.
    steps
        Steps to run instead of :func:`plan_steps` (for tests and partial runs).
    quiet
        No progress lines on stderr.

    Returns
    -------
    Result
        Kind ``run``: the status and time of each step and the report's paths.
    """
    from workbench.report import render, studyfile

    t0 = time.perf_counter()
    paths = ReportPaths.for_study(study.name, out)
    store.ensure_writable(paths.root)
    plan = plan_steps(study, paths) if steps is None else steps
    manifest = store.read_manifest(paths)
    old = manifest["steps"]
    manifest.update(
        study=study.name,
        study_hash=study.hash,
        study_dump=study.model_dump(mode="json"),
        study_file=studyfile.describe_study(study),
        code_version=store.code_version(),
        order=[s.name for s in plan],
        started=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )
    manifest["steps"] = {name: entry for name, entry in old.items() if name in manifest["order"]}
    with Progress("run", total=len(plan), quiet=quiet) as progress:
        for step in plan:
            progress.step(f"{step.title} ...", advance=0, force=True)
            entry = run_step(step, paths, old.get(step.name, {}), force=force)
            manifest["steps"][step.name] = entry
            store.write_manifest(paths, manifest)
            note = f" ({entry['wall_s']:.1f} s)" if "wall_s" in entry else ""
            progress.step(f"{step.name}: {entry['status']}{note}", force=True)
        progress.step("report ...", advance=0, force=True)
        report = render.render_report(paths, no_pdf=no_pdf)
    data = {
        "study": study.name,
        "study_hash": study.hash,
        "code_version": store.code_version(),
        "steps": [{"name": s.name, **manifest["steps"][s.name]} for s in plan],
        "html": str(paths.html),
        "pdf": None if no_pdf else str(paths.pdf),
        "pages": report.data.get("pages"),
        "report_s": report.data.get("render_s"),
        "wall_s": time.perf_counter() - t0,
    }
    return Result.create("run", data, study_name=study.name, study_hash=study.hash)


def command(
    *, study: Study, force: bool = False, out: Path | None = None, no_pdf: bool = False
) -> Result:
    """CLI entry point of ``workbench run`` (see :func:`run`)."""
    return run(study, out=out, force=force, no_pdf=no_pdf)


def format_text(result: Result) -> str:
    """A table of the steps (status, seconds) and where the report was written."""
    lines = [f"{'step':22s} {'status':12s} {'seconds':>8s}  note"]
    for s in result.data["steps"]:
        secs = s.get("wall_s")
        shown = f"{secs:8.2f}" if isinstance(secs, int | float) else f"{'':8s}"
        lines.append(f"{s['name']:22s} {s['status']:12s} {shown}  {s.get('message', '')}"[:160])
    lines.append(
        f"report: {result.data['html']}" + (f", {result.data['pdf']}" * bool(result.data["pdf"]))
    )
    lines.append(f"total: {result.data['wall_s']:.1f} s")
    return "\n".join(lines)


def bench_run_end_to_end() -> dict[str, Any]:
    """``run_end_to_end``: the default study cold (empty cache) and warm, against the 60 s target.

    There is no peer program that produces this report, so the reference is the issue's
    target of 60 s on a 2-core machine: ``ratio`` = 60 / cold seconds (above 1 meets it).
    "Cold" means an empty results cache; compiled CasADi artefacts in the workbench's own
    cache folder may still be warm.
    """
    from workbench.study import load_study

    study = load_study()
    folder = Path(tempfile.mkdtemp(prefix="workbench-bench-"))
    try:
        t0 = time.perf_counter()
        cold = run(study, out=folder, quiet=True)
        cold_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        run(study, out=folder, quiet=True)
        warm_s = time.perf_counter() - t1
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    statuses = {s["name"]: s["status"] for s in cold.data["steps"]}
    return {
        "workbench_s": cold_s,
        "peer": "target: 60 s on 2 cores (no peer tool renders this report)",
        "peer_s": 60.0,
        "ratio": 60.0 / cold_s,
        "warm_s": warm_s,
        "steps": statuses,
    }
