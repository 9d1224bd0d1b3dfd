"""Run the steps of ``workbench run``: find each step's function, reuse or compute, in parallel.

The parent process decides for every step whether it is unavailable (its module is not in this
build), cached (key and digest match; a corrupt saved result is reported with a
:class:`~workbench.errors.WorkbenchWarning` and recomputed) or to be computed. Steps to compute
run in forked worker processes, one per step (they are independent: each reads the study and
writes its own folder; a step may name steps it starts after, :attr:`Step.after`, for what it
reads from them, and the steps that begin the longest chains start first, :func:`priorities`);
a worker saves the result, draws its figures into the figure cache and sends back the step's
manifest entry. The parent writes the manifest after every step, so an interrupted run keeps
what finished, and stops its workers.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import importlib
import importlib.util
import inspect
import json
import multiprocessing
import os
import resource
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing import connection
from pathlib import Path
from typing import Any

from workbench.results import store
from workbench.results.record import Result
from workbench.results.store import ReportPaths
from workbench.runtime.executors import die_with_parent
from workbench.runtime.interrupts import deferred_interrupt
from workbench.runtime.threads import one_per_worker
from workbench.study.model import Study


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
    typical_s
        Typical seconds of a first (cold) computation, for ordering the first run; None for
        the group's (:data:`TYPICAL_S`). Later runs order by the last measured time.
    after
        Names of steps of the same run that this one starts after (those still to compute):
        they compute what it reads, e.g. the certificates that ``worstcase-bounds`` reads from
        the run's shared folder (:mod:`workbench.pipeline.shared`), so that it reads them
        instead of waiting for them in a worker while a core idles. Only the order depends on
        it: a step computes the same result whether they ran first or not.
    """

    name: str
    title: str
    group: str
    targets: tuple[str | Callable[..., Result], ...]
    study: Study
    args: dict[str, Any] = field(default_factory=dict)
    out: Path | None = None
    typical_s: float | None = None
    after: tuple[str, ...] = ()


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


def _outputs_present(step: Step, files: list[Any]) -> bool:
    if step.out is None:
        return True
    return step.out.is_dir() and all(Path(f).exists() for f in files if isinstance(f, str))


def _cached(step: Step, paths: ReportPaths, entry: dict[str, Any], key: str) -> bool:
    """Whether the saved result of *step* has this key and intact files (warns if corrupt)."""
    if entry.get("key") != key or entry.get("status") not in ("computed", "cached"):
        return False
    folder = paths.step(step.name)
    if not all((folder / name).is_file() for name in ("result.json", "arrays.npz")):
        return False  # never finished (a killed run mid-save) or removed: recompute, no warning
    digest = entry.get("digest")
    try:
        if digest is None:  # no digest recorded: the files must at least load
            files = store.load_verified(folder, None).data.get("files", [])
        else:  # the same bytes as the run wrote: they load, without decompressing the arrays
            actual = store.digest_folder(folder)
            if actual != digest:
                raise store.CorruptResult(
                    f"{folder}: files changed since they were saved (digest mismatch)"
                )
            files = _saved_files(folder) if step.out is not None else []
    except (store.CorruptResult, OSError) as exc:
        message = f"cached result of step {step.name} is corrupt, recomputing: {exc}"
        store.warn(message)
        return False
    return _outputs_present(step, files)


def _saved_files(folder: Path) -> list[Any]:
    """The ``files`` a saved result lists (its ``result.json`` alone is read)."""
    doc = json.loads((folder / "result.json").read_text())
    files = doc.get("data", {}).get("files", []) if isinstance(doc, dict) else []
    return files if isinstance(files, list) else []


def compute(step: Step, paths: ReportPaths, key: str) -> dict[str, Any]:
    """Compute one step, save its result, draw its figures; return its manifest entry."""
    from workbench.report import figures

    func, target, reason = resolve(step.targets)
    base = {"title": step.title, "group": step.group, "target": target, "args": step.args}
    t0, cpu0 = time.perf_counter(), cpu_seconds()
    try:
        if func is None:
            raise ImportError(reason)
        result = call_step(func, step)
        if result.data.get("interrupted") is True:  # a search that kept its best so far
            raise KeyboardInterrupt
        result.save(paths.step(step.name))
    except Exception as exc:  # a step's failure is shown in the report; the run goes on
        message = f"{type(exc).__name__}: {exc}"
        return {**base, "status": "failed", "message": message, "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    digest = store.digest_folder(paths.step(step.name))
    try:
        figures.prerender(paths, step.name, result, digest)
    except Exception:  # drawing again at rendering time shows the problem in the report
        pass
    return {
        **base,
        "status": "computed",
        "key": key,
        "digest": digest,
        "compute_s": wall,
        "wall_s": wall,
        "cpu_s": cpu_seconds() - cpu0,  # with its figures and the compilers it ran
        "study_hash": step.study.hash,
        "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def cpu_seconds() -> float:
    """CPU seconds (user and system) of this process and of the processes it waited for."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    waited = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + waited.ru_utime + waited.ru_stime


def triage(
    step: Step, paths: ReportPaths, entry: dict[str, Any], *, force: bool
) -> tuple[dict[str, Any] | None, str]:
    """Decide in the parent: an entry for an unavailable or cached step, or None and the key.

    A step whose last entry names a target that is still its first candidate found (by
    :func:`known_target`, without importing anything) is checked against the cache first, so
    that a run with every step cached imports none of the computing modules.
    """
    known = None if force else known_target(step.targets, entry.get("target"))
    if known is not None:
        key = _key(step, known)
        if _cached(step, paths, entry, key):
            base = {"title": step.title, "group": step.group, "target": known, "args": step.args}
            return {**entry, **base, "status": "cached", "wall_s": 0.0}, key
    func, target, reason = resolve(step.targets)
    base = {"title": step.title, "group": step.group, "target": target, "args": step.args}
    if func is None:
        message = f"not available in this build: {reason}"
        return {**base, "status": "unavailable", "message": message}, ""
    key = _key(step, target)
    if not force and target != known and _cached(step, paths, entry, key):
        return {**entry, **base, "status": "cached", "wall_s": 0.0}, key
    return None, key


def _key(step: Step, target: str) -> str:
    return store.cache_key(
        step=step.name,
        target=target,
        args=step.args,
        study_hash=step.study.hash,
        code=store.code_version(),
    )


def _module_exists(name: str) -> bool:
    """Whether module *name* is installed (its spec is found; the module itself is not run)."""
    if name in sys.modules:
        return True
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):  # a parent package missing, or a broken one
        return False


def known_target(targets: tuple[str | Callable[..., Result], ...], target: Any) -> str | None:
    """*target* when it is the first of the string *targets* whose module is installed.

    What :func:`resolve` would pick, told without importing: every candidate before *target*
    has no module (one that has may have landed since, so None: resolve it), and *target*'s
    module exists. The cache key holds the code version, so a function that was found in that
    module is still there when the key matches. None for callables and unknown targets.
    """
    if not isinstance(target, str):
        return None
    for candidate in targets:
        if not isinstance(candidate, str):
            return None
        module_name = candidate.split(":")[0]
        if candidate == target:
            return target if _module_exists(module_name) else None
        if _module_exists(module_name):
            return None
    return None


#: Typical seconds of a step by group, for ordering the first run (cold, 2 cores).
TYPICAL_S = {"worstcase": 8.0, "sweep": 2.0, "simulate": 4.0, "prove": 3.0, "export": 0.5}


def estimate_seconds(step: Step, entry: dict[str, Any]) -> float:
    """Expected seconds of *step*: its last measured time in *entry*, else its typical time."""
    seconds = entry.get("compute_s")
    if isinstance(seconds, int | float):
        return float(seconds)
    if step.typical_s is not None:
        return step.typical_s
    return TYPICAL_S.get(step.group, 1.0)


def priorities(steps: list[Step], previous: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Seconds from the start of each of *steps* to the end of the longest chain it begins.

    A step's :func:`estimate_seconds` plus the largest priority among the steps that come
    after it (:attr:`Step.after`), so that a step others wait for starts before an equally long
    one nobody waits for (a step in a cycle counts its own seconds alone).
    """
    by_name = {step.name: step for step in steps}
    waiting: dict[str, list[str]] = {name: [] for name in by_name}
    for step in steps:
        for name in step.after:
            if name in waiting:
                waiting[name].append(step.name)
    out: dict[str, float] = {}

    def chain(name: str, seen: frozenset[str]) -> float:
        if name in out:
            return out[name]
        own = estimate_seconds(by_name[name], previous.get(name, {}))
        later = [chain(n, seen | {name}) for n in waiting[name] if n not in seen | {name}]
        out[name] = own + max(later, default=0.0)
        return out[name]

    for name in by_name:
        chain(name, frozenset())
    return out


def execute(
    plan: list[Step],
    paths: ReportPaths,
    previous: dict[str, dict[str, Any]],
    *,
    force: bool,
    workers: int,
    done: Callable[[Step, dict[str, Any]], None],
    starting: Callable[[Step], None],
    idle: Callable[[], None] | None = None,
) -> None:
    """Run *plan*, calling ``done(step, entry)`` as each step finishes (in completion order).

    Parameters
    ----------
    plan
        The steps.
    paths
        Where results go.
    previous
        The manifest entries of the last run, by step name.
    force
        Recompute cached steps too.
    workers
        Worker processes for the steps to compute (1: in this process, in order).
    done, starting
        Callbacks for the manifest and progress.
    idle
        Called once in this process, when steps run side by side, as soon as every step has
        started and a worker's core is free: work for after the run (the report's imports)
        done while the last steps compute. Nothing is forked after it.
    """
    pending: list[tuple[Step, str]] = []
    for step in plan:
        entry, key = triage(step, paths, previous.get(step.name, {}), force=force)
        if entry is not None:
            done(step, entry)
        else:
            pending.append((step, key))
    if workers <= 1 or len(pending) <= 1:
        pending.sort(key=lambda sk: plan.index(sk[0]))
        while pending:
            step, key = pending.pop(next_ready(pending, set()) or 0)
            starting(step)
            done(step, compute(step, paths, key))
        return
    # Longest first (by the last run's time, else a typical one, with the steps that wait for
    # it), so no long step starts last; a step waits for the steps it comes after (Step.after)
    # that are still to compute.
    rank = priorities([step for step, _ in pending], previous)
    pending.sort(key=lambda sk: -rank[sk[0].name])
    context = multiprocessing.get_context("fork")
    running: dict[Any, tuple[Step, Any]] = {}  # receiving end -> (step, its process)
    # many steps to compute (a first run): the workers inherit their modules from the parent
    many = len(pending) >= PRELOAD_STEPS
    preloaded = False
    try:
        while pending or running:
            while pending and len(running) < workers:
                index = next_ready(pending, {s.name for s, _ in running.values()})
                if index is None:  # every pending step waits for a running one
                    break
                step, key = pending.pop(index)
                # a Ctrl-C while forking would be lost in the fork handlers, or leave a worker
                # that is not in `running` (and that the interpreter waits for at exit)
                with deferred_interrupt():
                    receive, send = context.Pipe(duplex=False)
                    args = (step, paths, key, send, os.getpid())
                    process = context.Process(target=_child, args=args)
                    process.start()
                    running[receive] = (step, process)
                    send.close()
                starting(step)
                if not preloaded:  # while the first step computes: the later ones inherit it
                    _preload([step for step, _ in pending] if many else [])
                    preloaded = True
            if idle is not None and not pending and len(running) < workers:
                idle()  # nothing left to start (so no fork follows) and a core is free
                idle = None
            for ready in connection.wait(list(running)):
                step, process = running.pop(ready)
                channel: Any = ready
                try:
                    entry = channel.recv()
                except EOFError:  # the worker died without an answer (a crash, a signal)
                    process.join()
                    entry = _died(step, process.exitcode)
                channel.close()
                process.join()
                if entry.get("status") == "interrupted":
                    raise KeyboardInterrupt
                done(step, entry)
    except BaseException:
        for _, process in running.values():
            process.terminate()
        for _, process in running.values():
            process.join()
        _collect_sent(running, done)
        raise


def _collect_sent(running: dict[Any, tuple[Step, Any]], done: Callable[..., None]) -> None:
    """Report the entries that stopped workers had sent but the parent had not read yet.

    Called once every worker has exited, so a read never waits: a pipe holds a whole entry, a
    cut one (a worker stopped while sending) or nothing. A computed step's result is saved
    before its entry is sent, so the next run reuses it instead of computing it again; cut
    entries, interrupted and failed ones are dropped (the next run computes those steps).
    """
    for receive, (step, _) in running.items():
        channel: Any = receive
        try:
            entry = channel.recv() if channel.poll() else None
        except Exception:  # noqa: BLE001 - a cut or unreadable message: nothing was reported
            entry = None
        finally:
            channel.close()
        if isinstance(entry, dict) and entry.get("status") == "computed":
            with contextlib.suppress(OSError):  # an unwritable manifest: recomputed next run
                done(step, entry)


def next_ready(pending: list[tuple[Step, str]], running: set[str]) -> int | None:
    """Index of the first pending step none of whose :attr:`Step.after` is pending or running.

    None when each waits for a running step; the first one when none can start and none runs
    (the steps wait for each other: the order is only a preference).
    """
    waiting = running | {step.name for step, _ in pending}
    for index, (step, _) in enumerate(pending):
        if not waiting.intersection(step.after):
            return index
    return None if running else 0


#: Modules the steps import inside their functions (not at their targets' top level), loaded
#: once by :func:`_preload`: the solver layer, the certificates, the design's bound, the proofs.
PRELOAD = (
    "cvxpy",
    "workbench.worstcase.certify.dispatch",
    "workbench.worstcase.record",
    "workbench.design.bound",
    "workbench.design.evaluate",
    "workbench.proofs",
    "workbench.sim.monte_carlo",
)


#: Steps to compute from which the parent also preloads the workers' modules (:func:`_preload`,
#: about 0.9 s of CPU); below it each worker imports what it needs, which costs less.
PRELOAD_STEPS = 4


def _preload(steps: list[Step]) -> None:
    """Import, once in the parent, what the workers would each import again: the figures'
    matplotlib and, given *steps*, every step's target module (:func:`resolve`) and
    :data:`PRELOAD`.

    Every worker is forked from the parent and inherits its modules, so a step no longer pays
    its imports (0.3 to 0.5 s of CPU each on the paper study, measured, about 20 workers in a
    first run) while the parent pays them once (0.9 s, while the first step computes; with no
    *steps*, for a run of a few steps, matplotlib only). Only
    imports: nothing is computed or solved here (a solver's thread pool would not survive the
    fork). A module that cannot be imported is left to the step that needs it, which reports
    why.
    """
    from workbench.report import figures

    with contextlib.suppress(ImportError):  # a figure module missing: reported by its step
        figures.preload()
    for step in steps:
        resolve(step.targets)
    for name in PRELOAD if steps else ():
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


def _child(step: Step, paths: ReportPaths, key: str, send: Any, parent: int) -> None:
    """Worker process: compute one step and send its manifest entry back.

    It dies with the run (*parent*): a killed run leaves no worker computing or writing.
    """
    signal.signal(signal.SIGINT, signal.default_int_handler)  # not the parent's fork-time one
    die_with_parent(parent)
    one_per_worker()  # the steps share the cores
    try:
        send.send(compute(step, paths, key))
    except KeyboardInterrupt:  # stop the whole run, as an interrupt of the parent does
        send.send({"status": "interrupted"})
    finally:
        send.close()


def _died(step: Step, exitcode: int | None) -> dict[str, Any]:
    func, target, _ = resolve(step.targets)
    return {
        "title": step.title,
        "group": step.group,
        "target": target,
        "args": step.args,
        "status": "failed",
        "message": f"the worker process computing {step.name} died (exit code {exitcode})",
    }
