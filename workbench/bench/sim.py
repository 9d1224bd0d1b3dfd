"""Benchmarks of the simulator, each measured beside its peer in the same run.

``closed_loop_40s() -> dict``
    The Fig. 6 closed loop (MRAC + SMC, design plant, chirp, 40 s, 1 kHz output): the compiled
    RK4 ``mapaccum`` against python-control's ``input_output_response`` of the same closed loop
    written as a ``control.nlsys`` with a numpy right-hand side (``solve_ivp_kwargs =
    {"max_step": 1e-3}``). Returns ``workbench_s`` (best of 5 runs, compile excluded and reported
    as ``build_s``), ``peer_s``, ``ratio`` = peer_s / workbench_s (target >= 300), and
    ``max_deviation`` (largest tip difference, m) with ``relative_deviation`` (over the peak).

``monte_carlo_1000() -> dict``
    1000 noise seeds of Fig. 3 (MRAC + SMC, design plant, 40 s each) through
    :func:`workbench.sim.monte_carlo.monte_carlo` on forked processes (target < 10 s wall, 2 cores).
    The peer is the same 1000 runs one by one in CasADi's virtual machine, extrapolated from 20
    measured runs; ``max_deviation`` (relative, on the peak) compares the Monte Carlo metrics of
    three seeds with single :func:`~workbench.sim.simulate.simulate_scenario` runs. Also reported:
    ``cpu_s`` (all processes) and the load average before the run, since the wall time on a
    shared machine depends on what else runs.

``simulator_reuse(calls=5) -> dict``
    Repeated :func:`~workbench.sim.simulate.simulate_scenario` calls of Fig. 2 (MRAC + SMC,
    design plant, the study's step and JIT) with the simulator reused from
    :mod:`workbench.sim.reuse` (after one warm-up call) against the same calls each building it
    afresh (:func:`workbench.sim.reuse.uncached`; the compiled library is found in the JIT's
    folder either way). ``workbench_s`` and ``peer_s`` are the totals over *calls*,
    ``build_s_per_call`` the difference per call, ``new_process_s`` the total when each call
    starts with an empty cache, as in a new process (the compiled simulator is then found
    through :mod:`workbench.sim.jit.index`), ``identical`` whether all gave the same bits;
    ``vm`` repeats the comparison in CasADi's virtual machine (``jit=False``).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from workbench.control.loop import ClosedLoop, build_closed_loop
from workbench.sim.signals import scenario_signals
from workbench.study.model import Study, load_study


def _design_plant(study: Study) -> Any:
    from workbench.plant.from_study import plant_for

    return plant_for(study, "design")


def peer_system(loop: ClosedLoop) -> Any:
    """The MRAC + SMC loop (n = 2, ideal derivative) as a python-control ``nlsys`` in numpy.

    Inputs ``(d, r, on)``, outputs ``(y, u, tip)``; the same equations as
    :func:`workbench.control.loop.build_closed_loop`, typed again from eqs 15-17, 30-36.
    """
    import control

    s = loop.setup
    P, K = s["plant"], s["controller"]
    A, B = np.array(P["A"]), np.array(P["B_u"]).ravel()
    C, Ctip = np.array(P["C"]).ravel(), np.array(P["C_tip"]).ravel()
    lam, p0, G, sgn = K["lambda_den"][1], K["p0"], np.array(K["gamma"]), K["sign_rho"]
    b1, b0 = K["reference_den"][1], K["reference_den"][2]
    km = K["reference_num"][0]
    eta, a, lam_s = K["smc"]["eta"], K["smc"]["a"], K["smc"]["lam"]
    npl = A.shape[0]

    def parts(x: np.ndarray, u_in: np.ndarray) -> tuple[Any, ...]:
        xp, w1, w2 = x[:npl], x[npl], x[npl + 1]
        phi, th, ym, ymd = x[npl + 2 : npl + 6], x[npl + 6 : npl + 10], x[npl + 10], x[npl + 11]
        d, r, on = u_in
        yp = C @ xp
        e1 = yp - ym
        w = np.array([w1, w2, yp, r])
        up = th @ w - phi @ (G * phi) * e1 * sgn
        us = -eta * np.tanh(a * (C @ (A @ xp) - ymd + lam_s * e1))
        return xp, w1, w2, phi, ym, ymd, d, r, on, yp, e1, w, up, us

    def update(t: float, x: np.ndarray, u_in: np.ndarray, params: Any) -> np.ndarray:
        xp, w1, w2, phi, ym, ymd, d, r, on, yp, e1, w, up, us = parts(x, u_in)
        u = on * (up + us)
        return np.concatenate(
            [
                A @ xp + B * (u + d),
                [-lam * w1 + on * up, -lam * w2 + yp],
                -p0 * phi + w,
                -on * G * e1 * phi * sgn,
                [ymd, -b0 * ym - b1 * ymd + km * r],
            ]
        )

    def output(t: float, x: np.ndarray, u_in: np.ndarray, params: Any) -> np.ndarray:
        xp, *_, on, yp, e1, w, up, us = parts(x, u_in)
        return np.array([yp, on * (up + us), Ctip @ xp])

    return control.nlsys(
        update,
        output,
        inputs=["d", "r", "on"],
        outputs=["y", "u", "tip"],
        states=loop.n_states,
        name="peer_loop",
    )


def closed_loop_40s() -> dict[str, Any]:
    """Fig. 6 closed loop, 40 s at 1 kHz: compiled RK4 against python-control; see above."""
    import control

    from workbench.sim.jit.compile import last_status
    from workbench.sim.simulate import rk4_simulator

    study = load_study()
    plant = _design_plant(study)
    loop = build_closed_loop(study, controller="mrac_smc", plant=plant, eta=study.eta_for("fig6"))
    d, r, on = scenario_signals(study, "fig6", plant)
    dt, n = study.simulation.dt, d.size
    t0 = time.perf_counter()
    sim = rk4_simulator(loop, dt=dt, n_steps=n, jit=True, jit_derivatives=False)
    build_s = time.perf_counter() - t0
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        tip = np.array(sim(loop.x0, d[None], r[None], on[None])[3]).ravel()
        times.append(time.perf_counter() - t0)
    ours = np.concatenate([[0.0], tip])
    sc = study.scenario("fig6")
    t = np.arange(n + 1) * dt
    ex = sc.excitation
    from workbench.sim.signals import linear_chirp

    d_peer = linear_chirp(
        t, amplitude=ex.amplitude, f0_hz=ex.f0_hz, f1_hz=ex.f1_hz, start=ex.start, stop=ex.stop
    )
    u_peer = np.vstack([d_peer, np.zeros_like(t), (t >= sc.control_on).astype(float)])
    peer = peer_system(loop)
    t0 = time.perf_counter()
    resp = control.input_output_response(
        peer, T=t, U=u_peer, X0=loop.x0, solve_ivp_kwargs={"max_step": 1e-3}
    )
    peer_s = time.perf_counter() - t0
    theirs = np.asarray(resp.outputs[2])
    dev = float(np.max(np.abs(ours - theirs)))
    workbench_s = min(times)
    return {
        "workbench_s": workbench_s,
        "peer": "python-control input_output_response (nlsys, RK45, max_step=1e-3)",
        "peer_s": peer_s,
        "ratio": peer_s / workbench_s,
        "target_ratio": 300,
        "max_deviation": dev,
        "relative_deviation": dev / float(np.max(np.abs(theirs))),
        "build_s": build_s,
        "jit": last_status(),
        "steps": n,
        "states": loop.n_states,
    }


def monte_carlo_1000(runs: int = 1000) -> dict[str, Any]:
    """1000 noise seeds of Fig. 3 on forked processes against serial VM runs; see above."""
    from workbench.sim.monte_carlo import monte_carlo
    from workbench.sim.scenario import metrics
    from workbench.sim.simulate import rk4_simulator, simulate_scenario

    study = load_study()
    plant = _design_plant(study)
    name, controller = "fig3", "mrac_smc"
    seeds = list(range(runs))
    monte_carlo(study, name, controller, seeds[:2], plant=plant, processes=1)  # warm the cache
    load_before = os.getloadavg()[0]
    c0, t0 = os.times(), time.perf_counter()
    out = monte_carlo(study, name, controller, seeds, plant=plant)
    wall = time.perf_counter() - t0
    c1 = os.times()
    cpu = (c1.children_user + c1.children_system + c1.user + c1.system) - (
        c0.children_user + c0.children_system + c0.user + c0.system
    )
    # peer: single runs in CasADi's virtual machine, one after the other
    loop = build_closed_loop(study, controller=controller, plant=plant, eta=study.eta_for(name))
    n = int(round(study.scenario(name).duration / study.simulation.dt))
    vm = rk4_simulator(loop, dt=study.simulation.dt, n_steps=n)
    measured = 20
    t0 = time.perf_counter()
    for s in seeds[:measured]:
        d, r, on = scenario_signals(study, name, plant, seed=s)
        vm(loop.x0, d[None], r[None], on[None])
    peer_s = (time.perf_counter() - t0) * runs / measured
    dev = 0.0
    for s in (0, runs // 2, runs - 1):
        single = metrics(simulate_scenario(study, name, controller, plant=plant, seed=s, jit=False))
        dev = max(dev, abs(single["peak"] - float(out["peak"][s])) / single["peak"])
    return {
        "workbench_s": wall,
        "peer": f"the same runs serially in CasADi's VM (extrapolated from {measured})",
        "peer_s": peer_s,
        "ratio": peer_s / wall,
        "runs": runs,
        "processes": os.cpu_count(),
        "target_s": 10.0,
        "within_target": wall < 10.0,
        "cpu_s": cpu,
        "cpu_s_per_run": cpu / runs,
        "load_average_before": load_before,
        "note": "wall time is shared with whatever else runs; cpu_s / processes is the wall "
        "time on otherwise idle cores",
        "all_finite": bool(np.all(out["finite"])),
        "max_deviation": dev,
        "rms_after_on_mean": float(np.mean(out["rms_after_on"])),
        "rms_after_on_std": float(np.std(out["rms_after_on"])),
    }


def _repeated(calls: int, jit: bool) -> tuple[float, float, float, bool]:
    """Seconds for *calls* Fig. 2 runs: reusing, as new processes, building afresh; same bits?

    "As new processes": the process's cache is emptied before each call, so a compiled
    simulator is found through :mod:`workbench.sim.jit.index` (in the VM it is built).
    """
    from workbench.sim import reuse
    from workbench.sim.simulate import simulate_scenario

    study = load_study()
    plant = _design_plant(study)

    def run() -> np.ndarray:
        tr = simulate_scenario(study, "fig2", "mrac_smc", plant=plant, jit=jit)
        return np.concatenate([tr.x.ravel(), tr.y, tr.u, tr.tip])

    first = run()  # warm-up: builds (and with jit compiles or loads) once
    t0 = time.perf_counter()
    reused = [run() for _ in range(calls)]
    ours = time.perf_counter() - t0
    fresh_process = []
    t0 = time.perf_counter()
    for _ in range(calls):
        reuse.clear()
        fresh_process.append(run())
    new_process = time.perf_counter() - t0
    with reuse.uncached():
        t0 = time.perf_counter()
        fresh = [run() for _ in range(calls)]
        theirs = time.perf_counter() - t0
    runs = [*reused, *fresh_process, *fresh]
    same = all(np.array_equal(first, v, equal_nan=True) for v in runs)
    return ours, new_process, theirs, same


def simulator_reuse(calls: int = 5) -> dict[str, Any]:
    """Repeated Fig. 2 runs, simulator reused against built afresh each call; see above."""
    from workbench.sim.jit.compile import last_status

    jit = load_study().simulation.jit
    ours, new_process, theirs, same = _repeated(calls, jit)
    status = last_status() if jit else "not used"
    vm_ours, _, vm_theirs, vm_same = _repeated(calls, False)
    return {
        "workbench_s": ours,
        "peer": f"the same {calls} simulate_scenario calls, each building its simulator afresh",
        "peer_s": theirs,
        "ratio": theirs / ours,
        "calls": calls,
        "build_s_per_call": (theirs - ours) / calls,
        "new_process_s": new_process,
        "identical": same,
        "jit": status,
        "vm": {
            "workbench_s": vm_ours,
            "peer_s": vm_theirs,
            "ratio": vm_theirs / vm_ours,
            "build_s_per_call": (vm_theirs - vm_ours) / calls,
            "identical": vm_same,
        },
    }
