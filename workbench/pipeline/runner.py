"""Run the steps of ``workbench run``: reuse or compute each one, in parallel.

The parent process decides for every step (:class:`~workbench.pipeline.step.Step`) whether it is
unavailable (its module is not in this build), cached or to be computed
(:func:`~workbench.pipeline.triage.triage`). Steps to compute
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
import multiprocessing
import os
import resource
import signal
import time
from collections.abc import Callable
from multiprocessing import connection
from typing import Any

from workbench.pipeline.step import Step, call_step, resolve
from workbench.pipeline.triage import known_target, triage
from workbench.results import store
from workbench.results.store import ReportPaths
from workbench.runtime.executors import die_with_parent
from workbench.runtime.interrupts import deferred_interrupt
from workbench.runtime.threads import one_per_worker

#: Step, resolve and call_step (:mod:`~workbench.pipeline.step`), triage and known_target
#: (:mod:`~workbench.pipeline.triage`) are also offered here, where callers have found them.
__all__ = [
    "Step",
    "call_step",
    "compute",
    "cpu_seconds",
    "estimate_seconds",
    "execute",
    "known_target",
    "next_ready",
    "priorities",
    "resolve",
    "triage",
]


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
