"""Parameter sweeps and Monte Carlo runs over a study, on local processes or a Dask cluster.

``workbench sweep [STUDY] --param PATH --values V1,V2,... --scenario S`` runs scenario ``S`` at
every point of the grid spanned by the ``--param``/``--values`` pairs (the first parameter varies
slowest, values in the order given) and reports, per point, the parameter values and the scenario's
metrics per controller (``rms, peak, rms_after_on, control_rms``, ...) as computed by
:func:`workbench.sim.scenario.run_scenario` on the scenario's own plant. With ``--worstcase`` each
point also runs the worst-case search (:mod:`workbench.worstcase.search.driver`). ``--seeds N``
turns each point into a Monte Carlo run over the scenario's noise seeds ``0 .. N-1`` and reports the
mean, standard deviation and the 5/50/95 % quantiles of every metric (per-seed samples in the
result's arrays).

Every point is validated (path, type, range) in the calling process before any work starts, so bad
input fails at once with a one-line :class:`~workbench.errors.ParameterError`
(:mod:`workbench.pipeline.sweep_points`). The points then run
through :func:`workbench.runtime.executors.run_tasks`; their order in the result is the grid order,
whatever executor ran them. An interrupted sweep returns the points that completed and says
``complete: false``; so does a sweep whose dask scheduler went away, with ``lost`` saying so in
one line (``workbench sweep`` then prints the result and exits with status 2).
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any

import numpy as np

from workbench.errors import (
    ParameterError,
    WorkbenchError,
    WorkbenchWarning,
)
from workbench.pipeline.sweep_points import check_noise, grid, point_value
from workbench.results.record import Result
from workbench.runtime.executors import DEFAULT_WORKERS, run_tasks
from workbench.runtime.limits import (
    loop_states,
    require_memory,
    samples_bytes,
    simulation_bytes,
)
from workbench.study.model import Study, with_overrides

QUANTILES = (0.05, 0.5, 0.95)
MC_METRICS = ("rms", "peak", "rms_after_on", "control_rms")
SEED_CHUNK = 50  # seeds per task: one batched simulation per controller and chunk
WORSTCASE_KEYS = tuple(
    "controller objective plant dbar horizon_s found bound fraction_of_bound method simulations"
    " interrupted".split()
)


def memory_bytes(
    study: Study,
    scenario: str,
    points: list[dict[str, Any]],
    seeds: int | None,
    workers: int,
) -> tuple[int, int]:
    """Estimated bytes of a sweep on *workers* local worker processes, and its longest run.

    Through the one estimate of :mod:`workbench.runtime.limits`: each worker holds one task at a
    time, a scenario at every controller (:func:`~workbench.runtime.limits.simulation_bytes` of that
    many runs of the loop) or a Monte Carlo chunk (:func:`workbench.sim.monte_carlo.memory_bytes` of
    :data:`SEED_CHUNK` seeds in one process); the parent collects every metric of every point (per
    seed with *seeds*). The largest point counts: a sweep may vary the duration, the step or the
    number of modes.
    """
    from workbench.control.loop import CONTROLLERS
    from workbench.sim.monte_carlo import memory_bytes as mc_bytes

    plant = study.scenario(scenario).plant
    modes_path = f"plant.{plant}_modes"
    steps = modes = 0
    for point in points:
        duration = point_value(study, point, f"scenarios.{scenario}.duration")
        steps = max(steps, int(round(duration / point_value(study, point, "simulation.dt"))))
        modes = max(modes, int(point_value(study, point, modes_path)))
    states = loop_states(study, plant) + 2 * (modes - int(point_value(study, {}, modes_path)))
    if seeds is None:
        task = simulation_bytes(steps, states, runs=len(CONTROLLERS))
        collected = len(points) * len(CONTROLLERS) * len(MC_METRICS)
    else:
        task = mc_bytes(steps, min(seeds, SEED_CHUNK), 1)
        collected = len(points) * seeds * len(CONTROLLERS) * len(MC_METRICS)
    return task * workers + samples_bytes(collected), steps


def evaluate_point(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task: the scenario (and optionally a worst-case search) at one study variant.

    Parameters
    ----------
    task : dict
        ``study`` (a :class:`Study`), ``overrides`` (dotted path -> value), ``scenario``,
        ``worstcase`` (bool) and, for Monte Carlo, ``seeds`` (a chunk of noise seeds).

    Returns
    -------
    dict
        ``{"metrics": {...}}`` (``{"samples": ...}`` for a task with ``seeds``), plus
        ``"worstcase"`` when asked; ``{"error": message}`` when the
        point's own input or numerics failed (a workbench error), which is an outcome.
    """
    try:
        study = with_overrides(task["study"], task["overrides"])
        if "seeds" in task:
            out: dict[str, Any] = {"samples": seed_samples(study, task["scenario"], task["seeds"])}
        else:
            out = {"metrics": scenario_metrics(study, task["scenario"])}
        if task["worstcase"]:
            out["worstcase"] = worstcase_metrics(study)
        return out
    except WorkbenchError as exc:
        return {"error": str(exc)}


def scenario_metrics(study: Study, scenario: str) -> dict[str, Any]:
    """Metrics per controller on the scenario's own plant (:func:`run_scenario`'s ``controllers``).

    Every controller of :data:`workbench.control.loop.CONTROLLERS` is simulated by
    :func:`workbench.sim.scenario.run_scenario`; each entry holds the numeric metrics of
    :data:`workbench.sim.scenario.METRICS` and ``diverged``.
    """
    from workbench.sim.scenario import METRICS as NUMERIC
    from workbench.sim.scenario import run_scenario

    plant = study.scenario(scenario).plant
    controllers = run_scenario(study, scenario, plants=(plant,)).data["controllers"]
    return {
        name: {**{m: float(values[m]) for m in NUMERIC}, "diverged": bool(values["diverged"])}
        for name, values in controllers.items()
    }


def seed_samples(study: Study, scenario: str, seeds: list[int]) -> dict[str, list[float]]:
    """Per-seed metrics ``<controller>.<metric>`` of :func:`workbench.sim.monte_carlo.monte_carlo`.

    One batch per controller in this process (the executor spreads the chunks); the metrics of
    :func:`workbench.sim.scenario.metrics` on the same samples, ``inf`` for a diverged run.
    """
    from workbench.control.loop import CONTROLLERS
    from workbench.sim.monte_carlo import monte_carlo

    out: dict[str, list[float]] = {}
    for c in CONTROLLERS:
        mc = monte_carlo(study, scenario, c, list(seeds), processes=1, jit=study.simulation.jit)
        bad = ~np.asarray(mc["finite"], bool)
        for m in MC_METRICS:
            out[f"{c}.{m}"] = np.where(bad, np.inf, np.asarray(mc[m], float)).tolist()
    return out


def worstcase_metrics(study: Study) -> dict[str, Any]:
    """Headline numbers of the study's worst-case search (``[worstcase]`` table) for mrac_smc.

    Objective ``peak``; method, budget and horizon from the study (sweepable, e.g.
    ``worstcase.dbar``). Wall-clock times are left out: results must not depend on the executor.
    """
    from workbench.pipeline.shared import certify_shared
    from workbench.worstcase.search.driver import search_worst_case

    certify = functools.partial(certify_shared, study.hash)  # once per run
    data = search_worst_case(
        study=study, controller="mrac_smc", objective="peak", certify=certify
    ).data
    return {k: data.get(k) for k in WORSTCASE_KEYS}


def _stats(samples: list[float]) -> dict[str, float | int]:
    """Mean, std (ddof 1), 5/50/95 % quantiles over the finite samples; ``diverged`` counts inf."""
    arr = np.asarray(samples, float)
    finite = arr[np.isfinite(arr)]
    out: dict[str, float | int] = {"n": int(finite.size), "diverged": int(np.isinf(arr).sum())}
    if finite.size == 0:
        return {
            **out,
            "mean": math.inf,
            "std": 0.0,
            **dict.fromkeys(("q05", "q50", "q95"), math.inf),
        }
    q = np.quantile(finite, QUANTILES)
    std = float(finite.std(ddof=1)) if finite.size > 1 else 0.0
    return {
        **out,
        "mean": float(finite.mean()),
        "std": std,
        "q05": float(q[0]),
        "q50": float(q[1]),
        "q95": float(q[2]),
    }


def run_sweep(
    *,
    study: Study,
    param: list[str],
    values: list[list[float]],
    scenario: str,
    executor: str = "local",
    scheduler: str | None = None,
    seeds: int | None = None,
    worstcase: bool = False,
    workers: int | None = None,
    quiet: bool = False,
) -> Result:
    """Run *scenario* over the grid of *param* x *values* (and noise seeds when *seeds*).

    Parameters
    ----------
    study : Study
        The base study.
    param, values : list
        Paired dotted paths and their values (see :func:`grid`); may be empty with *seeds*,
        which gives a plain Monte Carlo run of the study as it is.
    scenario : str
        Scenario name.
    executor : {"local", "dask"}
        See :func:`workbench.runtime.executors.run_tasks`.
    scheduler : str, optional
        Dask scheduler address.
    seeds : int, optional
        Monte Carlo over noise seeds ``0 .. seeds-1`` at every point.
    worstcase : bool
        Also run the worst-case search at every point.
    workers : int, optional
        Worker processes (default 2).
    quiet : bool
        No progress lines on stderr.

    Returns
    -------
    Result
        ``kind="sweep"``; ``data["points"]`` in grid order, each with ``index``, ``params``,
        ``status`` (``done``, ``error`` or ``missing``) and ``metrics``; ``complete``;
        ``lost`` (why the executor stopped early, or None).
    """
    study.scenario(scenario)
    if seeds is not None and (isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1):
        raise ParameterError(f"--seeds must be an integer >= 1, got {seeds!r}")
    if not param and seeds is None:
        raise ParameterError("--param must be given at least once (or --seeds for Monte Carlo)")
    points = grid(study, list(param), [list(v) for v in values])
    notes = [  # a trap: the scenario's own eta overrides smc.eta
        f"{p} does not act on {scenario}, whose own eta = {study.eta_for(scenario):g} overrides "
        f"it; sweep scenarios.{scenario}.eta instead"
        for p in param
        if p == "smc.eta" and study.scenario(scenario).eta is not None
    ]
    for note in notes:
        warnings.warn(note, WorkbenchWarning, stacklevel=2)
    chunks: list[list[int] | None] = [None]
    if seeds is not None:
        check_noise(study, scenario)
        chunks = [list(range(k, min(k + SEED_CHUNK, seeds))) for k in range(0, seeds, SEED_CHUNK)]
    tasks = []
    for point in points:
        for k, chunk in enumerate(chunks):
            task = {"study": study, "overrides": point, "scenario": scenario}
            task["worstcase"] = worstcase and k == 0  # the worst case does not depend on the seed
            tasks.append(task if chunk is None else {**task, "seeds": chunk})
    n_workers = min(workers or DEFAULT_WORKERS, len(tasks))
    local = n_workers if scheduler is None else 0  # a running scheduler's workers are not here
    need, steps = memory_bytes(study, scenario, points, seeds, local)
    count = f"{len(points)} point{'s' if len(points) != 1 else ''}"
    runs = f"--seeds {seeds} at {count}" if seeds else count
    require_memory(
        need,
        f"{runs} on {n_workers} workers (--workers) with scenarios.{scenario}.duration / "
        f"simulation.dt = {steps} steps",
    )
    options: dict[str, Any] = {"executor": executor, "scheduler": scheduler, "workers": workers}
    batch = run_tasks(evaluate_point, tasks, label="sweep", quiet=quiet, **options)
    per = len(chunks)
    outcomes = [list(batch.results[i * per : (i + 1) * per]) for i in range(len(points))]
    entries = [_entry(i, p, outcomes[i], chunks, worstcase) for i, p in enumerate(points)]
    arrays: dict[str, np.ndarray] = {}
    for i, entry in enumerate(entries):
        for key, samples in entry.pop("_samples", {}).items():
            arrays.setdefault(key, np.full((len(points), seeds or 0), np.nan))[i] = samples
    data = {
        "scenario": scenario,
        "params": list(param),
        "values": [[p[k] for p in points] for k in param] if points else [],
        "seeds": seeds,
        "worstcase": worstcase,
        "executor": batch.executor,
        "workers": batch.workers,
        "complete": batch.complete,
        "interrupted": batch.interrupted,
        "lost": batch.lost,
        "tasks_done": int(sum(batch.done)),
        "tasks_total": len(tasks),
        "notes": notes,
        "points": entries,
    }
    return Result.create("sweep", data, study_name=study.name, study_hash=study.hash, arrays=arrays)


def _entry(
    index: int,
    point: dict[str, Any],
    outcomes: list[Any],
    chunks: list[list[int] | None],
    worstcase: bool,
) -> dict[str, Any]:
    """The JSON entry of one grid point from its task outcomes (one, or one per seed chunk)."""
    entry: dict[str, Any] = {"index": index, "params": point}
    finished = [o for o in outcomes if o is not None]
    errors = [o["error"] for o in finished if "error" in o]
    entry["status"] = "missing" if len(finished) < len(outcomes) else "error" if errors else "done"
    if errors:
        entry["error"] = errors[0]
    if worstcase:
        entry["worstcase"] = (outcomes[0] or {}).get("worstcase")
    if chunks == [None]:
        entry["metrics"] = (outcomes[0] or {}).get("metrics")
        return entry
    samples: dict[str, np.ndarray] = {}
    for chunk, outcome in zip(chunks, outcomes, strict=True):
        got = (outcome or {}).get("samples") or {}
        for key in got:
            samples.setdefault(key, np.full(sum(len(c or ()) for c in chunks), np.nan))
        for key in samples:
            samples[key][chunk[0] : chunk[-1] + 1] = got.get(key, np.nan)  # type: ignore[index]
    entry["seeds_done"] = sum(len(c or ()) for c, o in zip(chunks, outcomes, strict=True) if o)
    metrics: dict[str, Any] = {}
    for key, values in samples.items():
        c, m = key.split(".", 1)
        metrics.setdefault(c, {})[m] = _stats(values[~np.isnan(values)].tolist())
    entry["metrics"] = metrics or None
    entry["_samples"] = samples
    return entry


def controller_order(points: list[dict[str, Any]]) -> list[str]:
    """Controllers present in *points*, in :data:`~workbench.control.loop.CONTROLLERS` order."""
    from workbench.control.loop import CONTROLLERS

    names = {c for p in points for c in (p.get("metrics") or {})}
    return sorted(names, key=lambda c: (CONTROLLERS.index(c) if c in CONTROLLERS else 99, c))


def table(result: Result, *, metric: str = "rms_after_on") -> tuple[list[str], list[list[Any]]]:
    """Header and rows (one per point) of *metric* per controller, for reports and text output."""
    data = result.data
    points = data["points"]
    controllers = controller_order(points)
    header = list(data["params"]) + [f"{c}.{metric}" for c in controllers] + ["status"]
    rows = []
    for p in points:
        metrics = p.get("metrics") or {}
        cells: list[Any] = [p["params"][k] for k in data["params"]]
        for c in controllers:
            value = metrics.get(c, {}).get(metric)
            cells.append(value["mean"] if isinstance(value, dict) else value)
        rows.append(cells + [p["status"]])
    return header, rows
