"""``workbench run``: every step of a study, cached, then the HTML and PDF report.

The steps, in the order the report shows them: modal analysis (as given and calibrated),
every scenario, every proof, the worst-case studies and searches, the symbolic export in each
format, and the sweeps the study lists. Each step calls the library function that computes it
(the one its ``workbench`` subcommand calls) and saves the returned
:class:`~workbench.results.record.Result` under
``reports/<study>/results/<step>/``. A step whose module is not importable is recorded as
*unavailable* and the run goes on; a step that raises is recorded as *failed* with its
message; the report shows both.

Steps to compute run side by side in forked processes, the longest chain first, as they are
independent (see :mod:`workbench.pipeline.runner`); a certificate that two steps compute is
computed once per run and shared through ``results/.certificates`` (see
:mod:`workbench.pipeline.shared`), and the adaptive certificates of ``worstcase-bounds`` are
steps of their own that it starts after (see :mod:`workbench.pipeline.certificates`). A step
is not recomputed when its cache key (the study's content hash, the code version, the step's
arguments; see :mod:`workbench.results.store`) is unchanged and its saved files still have the
digest written with them. A saved result that cannot be read or was altered is recomputed with a
:class:`~workbench.errors.WorkbenchWarning`, never used. ``force=True`` recomputes all. The
report is re-rendered only when a step's outcome, the study or the report's code changed.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any

from workbench.export.write import FORMATS
from workbench.pipeline import certificates, runner, shared
from workbench.pipeline.step import Step
from workbench.results import store
from workbench.results.record import Result
from workbench.results.store import ReportPaths
from workbench.runtime.progress import Progress
from workbench.study.model import Study, with_overrides

__all__ = ["Step", "plan_steps", "redesign_steps", "run"]

WORSTCASE_TARGETS = (
    "workbench.pipeline.studies:worstcase_studies",
    "workbench.worstcase.search.driver:worstcase_studies",
)
#: Worst-case peak searches shown with their figure: a linear loop with a known bound, and the
#: paper's controller.
WORSTCASE_CONTROLLERS = ("fixed", "mrac_smc")
#: Typical cold seconds of the longest steps on 2 cores (the default study), so that the first
#: run starts them first: each adaptive certificate of the certified bounds, the search that
#: certifies ``mrac_smc``, the worst-case studies; the certified bounds themselves (which read
#: those certificates, so start after them) take their searches and linear certificates. They
#: only order the steps.
TYPICAL_S = {
    "certificate": 30.0,
    "worstcase-mrac_smc": 25.0,
    "worstcase": 20.0,
    "worstcase-bounds": 15.0,
}


def plan_steps(study: Study, paths: ReportPaths) -> list[Step]:
    """The steps of ``workbench run`` for *study*, in the order the report shows them."""
    cal = study.calibration
    modes = ("workbench.beam.modes:natural_frequencies",)
    steps = [Step("modes", "Modal analysis", "modes", modes, study)]
    # Table III is shown as given and calibrated: the study's own mode, then the other one.
    if cal.mode == "as_given":
        other, name, title = "calibrated", "modes-calibrated", "calibrated"
    else:
        other, name, title = "as_given", "modes-as-given", "Tables I-II as given"
    steps.append(
        Step(
            name,
            f"Modal analysis, {title}"
            + (f" ({cal.parameter} fitted to {cal.target})" if other == "calibrated" else ""),
            "modes",
            modes,
            with_overrides(study, {"calibration.mode": other}),
        )
    )
    for name in study.scenarios:
        steps.append(
            Step(
                f"simulate-{name}",
                f"Scenario {name}",
                "simulate",
                ("workbench.sim.scenario:run_scenario",),
                study,
                {"name": name},
            )
        )
    steps.append(
        Step("prove", "Proof claims", "prove", ("workbench.verify.claims:check_claims",), study)
    )
    steps.append(
        Step(
            "worstcase",
            "Worst-case studies",
            "worstcase",
            WORSTCASE_TARGETS,
            study,
            typical_s=TYPICAL_S["worstcase"],
        )
    )
    # its adaptive certificates, a step for each adaptive loop, run side by side before it
    groups = certificates.costly_groups(study, exclude=WORSTCASE_CONTROLLERS)
    for controller, dbars in groups:
        steps.append(
            Step(
                certificates.step_name(controller),
                f"Certified bounds, {controller} at dbar {', '.join(f'{d:g}' for d in dbars)}",
                "certificate",
                ("workbench.pipeline.certificates:certificate_step",),
                study,
                {"controller": controller, "dbars": list(dbars)},
                typical_s=TYPICAL_S["certificate"] * len(dbars),
            )
        )
    searched = [f"worstcase-{c}" for c in WORSTCASE_CONTROLLERS]
    steps.append(
        Step(
            "worstcase-bounds",
            "Certified worst-case bounds",
            "worstcase",
            ("workbench.pipeline.brackets:bound_brackets",),
            study,
            typical_s=TYPICAL_S["worstcase-bounds"],
            after=(*(certificates.step_name(c) for c, _ in groups), *searched),
        )
    )
    for controller in WORSTCASE_CONTROLLERS:
        steps.append(
            Step(
                f"worstcase-{controller}",
                f"Worst-case search, {controller}",
                "worstcase",
                ("workbench.pipeline.run:worstcase_search",),
                study,
                {"controller": controller, "objective": "peak"},
                typical_s=TYPICAL_S.get(f"worstcase-{controller}"),
            )
        )
    steps += redesign_steps(study)  # the committed redesign
    for fmt in FORMATS:
        steps.append(
            Step(
                f"export-{fmt}",
                f"Export ({fmt})",
                "export",
                ("workbench.export.write:write_export",),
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
                ("workbench.pipeline.sweeps:run_sweep",),
                study,
                {
                    "param": [sweep.param],
                    "values": [list(sweep.values)],
                    "scenario": sweep.scenario,
                },
            )
        )
    return steps


def worstcase_search(*, study: Study, controller: str, objective: str) -> Result:
    """The ``worstcase-<controller>`` step: the search of ``workbench worstcase``, its
    certificate computed once per run (``worstcase-bounds`` needs it too, see
    :mod:`workbench.pipeline.shared`)."""
    from workbench.worstcase.search.driver import search_worst_case

    return search_worst_case(
        study=study,
        controller=controller,
        objective=objective,
        certify=functools.partial(shared.certify_shared, study.hash),
    )


def redesign_steps(study: Study) -> list[Step]:
    """The steps of the committed redesign (none when the study names none).

    See :mod:`workbench.design.redesign`: its step functions read the saved redesign and
    compute on it; the digests of the two files make a changed file a new step.
    """
    from workbench.design.redesign import file_digest, files

    found = files(study)
    if found is None:
        return []
    redesign, result = found
    digests = {"redesign": file_digest(redesign), "result": file_digest(result)}
    here = "workbench.design.redesign"
    return [
        Step(
            "redesign-result",
            "Redesign: design result",
            "redesign",
            (f"{here}:result_step",),
            study,
            {"digest": digests["result"]},
        ),
        Step(
            "redesign-claims",
            "Redesign: proof claims",
            "redesign",
            (f"{here}:claims_step",),
            study,
            {"digest": digests["redesign"]},
        ),
        Step(
            "redesign-bound",
            "Redesign: certified bound",
            "redesign",
            (f"{here}:bound_step",),
            study,
            {"digest": digests["redesign"]},
            typical_s=20.0,  # one adaptive certificate: start it early in a first run
        ),
        Step(
            "redesign-scenarios",
            "Redesign: Figs 2-6",
            "redesign",
            (f"{here}:scenarios_step",),
            study,
            {"digest": digests["redesign"]},
        ),
    ]


def _forget_replaced(
    paths: ReportPaths,
    manifest: dict[str, Any],
    started: set[str],
    old: dict[str, dict[str, Any]],
) -> None:
    """Drop the last run's entries of stopped steps whose folder now holds another result.

    A step's worker saves its new result (atomically) and then reports it; a run stopped in
    between leaves a complete new result in the folder and the last run's entry, with the last
    run's digest, in the manifest. The next run would call that result corrupt (with a warning)
    and recompute it; without the entry it recomputes it quietly, as any step never finished.
    """
    stale = []
    for name in started:
        before = old.get(name)
        if before is None or manifest["steps"].get(name) is not before:
            continue  # no entry of the last run, or reported in this run
        digest = before.get("digest")
        if digest is None:  # nothing the folder could contradict
            continue
        try:
            replaced = store.digest_folder(paths.step(name)) != digest
        except OSError:  # no complete result: the next run recomputes it without a warning
            continue
        if replaced:
            stale.append(name)
    for name in stale:
        del manifest["steps"][name]
    if stale:  # an unwritable manifest: the next run warns as before, the interrupt goes on
        with contextlib.suppress(OSError):
            store.write_manifest(paths, manifest)


def _prepare_report(*, pdf: bool) -> None:
    """What rendering the report loads before it starts, loaded while the last steps compute
    (:func:`workbench.report.render.prepare`: the imports of Jinja2 and WeasyPrint and
    WeasyPrint's font set-up). A failure is left to the rendering, which reports it."""
    with contextlib.suppress(Exception):
        from workbench.report import render

        render.prepare(pdf=pdf)


def _report_key(paths: ReportPaths, manifest: dict[str, Any], no_pdf: bool) -> str:
    """What the report is rendered from: step outcomes, the study, and the report's own code."""
    parts = {
        "steps": {
            name: [
                "ok" if e.get("status") in ("computed", "cached") else e.get("status"),
                e.get("digest"),
                e.get("message"),
            ]
            for name, e in manifest["steps"].items()
        },
        "order": manifest["order"],
        "study": manifest["study_hash"],
        "study_file": manifest["study_file"],
        "code": store.report_code_version(),
        "pdf": not no_pdf,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run(
    study: Study,
    *,
    out: str | Path | None = None,
    force: bool = False,
    no_pdf: bool = False,
    steps: list[Step] | None = None,
    quiet: bool = False,
    workers: int | None = None,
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
    workers
        Processes computing steps side by side (default: the CPU count, at most 4).

    Returns
    -------
    Result
        Kind ``run``: the status and time of each step and the report's paths.

    Examples
    --------
    Every step of the paper's study, a few minutes on two cores the first time:

    >>> import tempfile, workbench as wb
    >>> with tempfile.TemporaryDirectory() as reports:
    ...     result = wb.run(wb.load_study(), out=reports, no_pdf=True, quiet=True)
    ...     print(sorted({step["status"] for step in result.data["steps"]}))
    ['computed']
    """
    t0 = time.perf_counter()
    paths = ReportPaths.for_study(study.name, out)
    store.ensure_writable(paths.root)
    with store.exclusive(paths):
        return _run_locked(study, paths, force, no_pdf, steps, quiet, workers, t0)


def _run_locked(
    study: Study,
    paths: ReportPaths,
    force: bool,
    no_pdf: bool,
    steps: list[Step] | None,
    quiet: bool,
    workers: int | None,
    t0: float,
) -> Result:
    from workbench.study import text as studyfile

    store.remove_leftovers(paths)
    plan = plan_steps(study, paths) if steps is None else steps
    manifest = store.read_manifest(paths)
    old = manifest["steps"]
    previous_report = manifest.get("report_key")
    manifest.update(
        study=study.name,
        study_hash=study.hash,
        study_dump=study.model_dump(mode="json"),
        study_file=studyfile.describe_study(study),
        code_version=store.code_version(),
        order=[s.name for s in plan],
        started=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )
    manifest.pop("report_key", None)
    manifest["steps"] = {name: entry for name, entry in old.items() if name in manifest["order"]}
    count = workers if workers is not None else min(4, os.cpu_count() or 1)
    with Progress("run", total=len(plan), quiet=quiet) as progress:
        started: set[str] = set()

        def starting(step: Step) -> None:
            started.add(step.name)
            progress.step(f"{step.title} ...", advance=0, force=True)

        def done(step: Step, entry: dict[str, Any]) -> None:
            manifest["steps"][step.name] = entry
            if entry["status"] not in ("cached", "unavailable"):  # those are written later,
                store.write_manifest(paths, manifest)  # with the next step or the report's key
            note = f" ({entry['wall_s']:.1f} s)" if "wall_s" in entry else ""
            progress.step(f"{step.name}: {entry['status']}{note}", force=True)

        # a certificate two steps need is computed once (see workbench.pipeline.shared)
        with shared.run_folder(paths.results / ".certificates"):
            try:
                runner.execute(
                    plan,
                    paths,
                    old,
                    force=force,
                    workers=count,
                    done=done,
                    starting=starting,
                    idle=functools.partial(_prepare_report, pdf=not no_pdf),
                )
            except BaseException:  # an interrupt: the manifest describes what the folders hold
                _forget_replaced(paths, manifest, started, old)
                raise
        key = _report_key(paths, manifest, no_pdf)
        fresh = paths.html.is_file() and (no_pdf or paths.pdf.is_file())
        if key == previous_report and fresh and not force:
            progress.step("report: unchanged", advance=0, force=True)
            report_data: dict[str, Any] = {"render_s": 0.0, "pages": manifest.get("pages")}
        else:
            from workbench.report import render  # jinja2, matplotlib, weasyprint: when drawn

            progress.step("report ...", advance=0, force=True)
            cpu0 = runner.cpu_seconds()
            report_data = render.render_report(
                paths,
                no_pdf=no_pdf,
                progress=lambda words: progress.step(f"report: {words}", advance=0),
            ).data
            report_data["cpu_s"] = runner.cpu_seconds() - cpu0
            manifest["pages"] = report_data.get("pages")
        manifest["report_key"] = key
        store.write_manifest(paths, manifest)
    data = {
        "study": study.name,
        "study_hash": study.hash,
        "code_version": store.code_version(),
        "steps": [{"name": s.name, **manifest["steps"][s.name]} for s in plan],
        "html": str(paths.html),
        "pdf": None if no_pdf else str(paths.pdf),
        "pages": report_data.get("pages"),
        "report_s": report_data.get("render_s"),
        "report_cpu_s": report_data.get("cpu_s"),
        "wall_s": time.perf_counter() - t0,
    }
    return Result.create("run", data, study_name=study.name, study_hash=study.hash)
