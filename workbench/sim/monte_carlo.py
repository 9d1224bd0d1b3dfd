"""Monte Carlo over noise seeds: per-seed tip metrics of one scenario, no state history kept.

``monte_carlo(study, scenario_name, controller, seeds, *, plant=None, processes=None, jit=True,
chunk=50) -> dict[str, np.ndarray]``: per-seed ``rms``, ``rms_after_on``, ``peak``,
``control_rms``, ``finite`` over forked processes. With ``jit`` the runs go :data:`LANES` at a
time through :func:`workbench.sim.integrators.rk4_summary_lanes` (one compiled loop whose variables
are SIMD vectors of the runs, each run getting exactly the numbers of a single run), else one by
one through :func:`workbench.sim.integrators.rk4_summary_simulator`. Lockstep batching through
CasADi's ``map`` (K runs in one compiled call, scalar code) gave no gain per run (CPU per 40 s
run: 11.7 ms for K = 1, 13.0 ms for K = 4, 18.7 ms for K = 8); the vectorised loop did (fig3,
40 s: 5.5 ms for K = 1, 3.0 ms for K = 2, 2.3 ms for K = 4, 2.2 ms for K = 8).
"""

from __future__ import annotations

import multiprocessing
import os
from typing import Any

import casadi as ca
import numpy as np

from workbench.control.loop import ClosedLoop, build_closed_loop
from workbench.errors import ParameterError
from workbench.plant.from_study import plant_for
from workbench.plant.model import Plant
from workbench.runtime.limits import require_memory, samples_bytes, simulation_bytes
from workbench.sim.integrators import rk4_summary_lanes, rk4_summary_simulator
from workbench.sim.signals import excitation_signal, noise_signal, scenario_signals, step_times
from workbench.study.model import Study

_MC: dict[str, Any] = {}
LANES = 4  # runs a compiled Monte Carlo call advances in lockstep (see the module docstring)


def _bind(f: ca.Function, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> Any:
    """``f.buffer()`` bound to C-contiguous float arrays (kept alive by the caller)."""
    bound: Any = f.buffer()  # (FunctionBuffer, trigger); the stubs want a size the typemap fills
    buf, run = bound
    for i, a in enumerate(inputs):
        buf.set_arg(i, a.data)
    for i, a in enumerate(outputs):
        buf.set_res(i, a.data)
    return bound


def _mc_runs(
    seeds: list[int],
    loop: ClosedLoop,
    excitation: np.ndarray,
    tm: np.ndarray,
    noise: Any,
    shared: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Final states ``(len(seeds), nx)`` and running sums ``(len(seeds), 5)`` of the seeds.

    Through the lockstep simulator ``_MC["lanes"]`` (K runs a call, the last group padded
    with copies of its last run) when there is one, else run by run through ``_MC["sim"]``.
    Inputs and outputs are numpy arrays bound to the Function's buffers once: a call through
    the usual typemaps converts each 40000-sample row to a DM (about 2.5 ms a row, four rows a
    run: more than the run itself).
    """
    n, nx, m = tm.size, loop.n_states, len(seeds)
    xfs, accs = np.empty((m, nx)), np.empty((m, 5))
    lanes: ca.Function | None = _MC.get("lanes")
    k = lanes.size2_in(0) if lanes is not None else 1
    d = np.empty((k, n))
    x0 = np.tile(np.asarray(loop.x0, float), (k, 1))
    rows = [np.tile(np.asarray(v, float), (k, 1)) for v in shared]
    xf, acc = np.empty((k, nx)), np.empty((k, 5))
    buf, run = _bind(lanes if lanes is not None else _MC["sim"], [x0, d, *rows], [xf, acc])
    for lo in range(0, m, k):
        group = seeds[lo : lo + k]
        for q, s in enumerate(group):
            np.add(excitation, noise_signal(tm, noise, seed=s), out=d[q])
        d[len(group) :] = d[len(group) - 1]
        run()
        xfs[lo : lo + len(group)] = xf[: len(group)]
        accs[lo : lo + len(group)] = acc[: len(group)]
    del buf
    return xfs, accs


def _mc_chunk(seeds: list[int]) -> dict[str, np.ndarray]:
    st, name, loop, plant = _MC["study"], _MC["scenario"], _MC["loop"], _MC["plant"]
    sc = st.scenario(name)
    dt = st.simulation.dt
    _, r, on = scenario_signals(st, name, plant, seed=seeds[0])
    n = r.size
    tm = step_times(dt, n)
    excitation = excitation_signal(tm, sc.excitation, plant)  # the same for every seed
    after = ((np.arange(n) + 1) * dt >= sc.control_on - 1e-9 * dt).astype(float)[None]
    # the sample at t = 0 (outputs at x0) counts too, as in simulate_scenario
    _, u0, tip0 = (float(v) for v in loop.rhs(loop.x0, 0.0, r[0], on[0])[1:])
    n_after = after.sum() + (sc.control_on <= 0)
    xfs, accs = _mc_runs(seeds, loop, excitation, tm, sc.noise, (r, on, after[0]))
    out: dict[str, list[float]] = {k: [] for k in ("rms", "rms_after_on", "peak", "control_rms")}
    finite = []
    for xf, acc in zip(xfs, accs, strict=True):
        a2 = acc[1] + (tip0**2 if sc.control_on <= 0 else 0.0)
        out["rms"].append(float(np.sqrt((acc[0] + tip0**2) / (n + 1))))
        out["rms_after_on"].append(float(np.sqrt(a2 / n_after)))
        out["peak"].append(float(max(acc[2], abs(tip0))))
        out["control_rms"].append(float(np.sqrt((acc[3] + u0**2) / (n + 1))))
        finite.append(bool(np.isfinite(xf).all() and np.isfinite(acc).all()))
    result = {k: np.array(v) for k, v in out.items()}
    result["finite"] = np.array(finite)
    return result


#: Per-seed values a Monte Carlo run returns (four metrics and ``finite``).
SEED_VALUES = 5


def memory_bytes(n_steps: int, n_seeds: int, processes: int) -> int:
    """Estimated bytes of a Monte Carlo run (:func:`workbench.runtime.limits.simulation_bytes`).

    Each of the *processes* (and the parent, which builds the simulator, when they are forked)
    holds :data:`LANES` runs at once, with no state history; the parent collects
    :data:`SEED_VALUES` values per seed.
    """
    copies = processes + 1 if processes > 1 else 1
    held = simulation_bytes(n_steps, 0, runs=LANES) * copies
    return held + samples_bytes(n_seeds * SEED_VALUES)


def monte_carlo(
    study: Study,
    scenario_name: str,
    controller: str,
    seeds: list[int],
    *,
    plant: Plant | None = None,
    processes: int | None = None,
    jit: bool = True,
    chunk: int = 50,
) -> dict[str, np.ndarray]:
    """Per-seed tip metrics of *scenario_name* under *controller* for every noise seed.

    Each run goes through :func:`workbench.sim.integrators.rk4_summary_lanes` (with ``jit``,
    :data:`LANES` runs a call) or :func:`workbench.sim.integrators.rk4_summary_simulator` (final
    state and running sums only, compiled once in the parent and inherited by ``processes``
    forked workers, default ``os.cpu_count()``), in chunks of ``chunk`` seeds. Returns arrays
    ``rms``, ``rms_after_on``, ``peak``, ``control_rms`` (the metrics of
    :func:`workbench.sim.scenario.metrics`, same samples) and ``finite``, in seed order.
    A run whose :func:`memory_bytes` exceed the available memory is refused before any work
    (:func:`workbench.runtime.limits.require_memory`).

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.with_overrides(
    ...     wb.load_study(), {"scenarios.fig3.duration": 2.0, "scenarios.fig3.control_on": 0.5}
    ... )
    >>> runs = wb.monte_carlo(study, "fig3", "mrac_smc", [1, 2, 3], jit=False, processes=1)
    >>> sorted(runs), runs["rms"].shape, bool(runs["finite"].all())
    (['control_rms', 'finite', 'peak', 'rms', 'rms_after_on'], (3,), True)
    """
    sc = study.scenario(scenario_name)
    if sc.noise is None:
        raise ParameterError(f"scenarios.{scenario_name} has no noise to draw seeds for")
    if not seeds:
        raise ParameterError("seeds must be a non-empty list of integers >= 0")
    n_steps = int(round(sc.duration / study.simulation.dt))
    parts = [list(seeds[i : i + chunk]) for i in range(0, len(seeds), chunk)]
    workers = max(1, min(processes or (os.cpu_count() or 1), len(parts)))
    require_memory(
        memory_bytes(n_steps, len(seeds), workers),
        f"{len(seeds)} seeds of scenarios.{scenario_name}.duration / simulation.dt = {n_steps} "
        f"steps on {workers} processes",
    )
    p = plant if plant is not None else plant_for(study, sc.plant)
    loop = build_closed_loop(
        study, controller=controller, plant=p, eta=study.eta_for(scenario_name)
    )
    dt = study.simulation.dt
    lanes = rk4_summary_lanes(loop, dt=dt, n_steps=n_steps, lanes=LANES) if jit else None
    sim = rk4_summary_simulator(loop, dt=dt, n_steps=n_steps, jit=jit) if lanes is None else None
    _MC.update(study=study, scenario=scenario_name, loop=loop, plant=p, sim=sim, lanes=lanes)
    if workers == 1:
        results = [_mc_chunk(part) for part in parts]
    else:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            results = pool.map(_mc_chunk, parts)
    return {k: np.concatenate([res[k] for res in results]) for k in results[0]}
