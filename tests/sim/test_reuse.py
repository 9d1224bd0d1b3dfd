"""Reused simulators: the numbers of a fresh build, a new build for any change of the key."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from workbench.control.loop import ClosedLoop, build_closed_loop
from workbench.plant.model import Plant, modal_plant
from workbench.runtime.executors import run_tasks
from workbench.sim import integrators, reuse
from workbench.sim.integrators import cvodes_simulator, rk4_simulator, rk4_summary_simulator
from workbench.sim.jit import compile as jit
from workbench.study.model import load_study

STUDY = load_study()
DT, N = 1e-3, 300


def _plant() -> Plant:
    """A one-mode plant 1.2 / (s^2 + 0.18 s + 81) (tip = eta_1)."""
    return modal_plant(
        name="design",
        omegas=np.array([9.0]),
        zetas=np.array([0.01]),
        b_modal=np.array([1.5]),
        c_modal=np.array([0.8]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )


def _loop(eta: float = 2.0) -> ClosedLoop:
    return build_closed_loop(STUDY, controller="mrac_smc", plant=_plant(), eta=eta)


def _inputs(n: int = N) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(11)
    d = np.repeat(rng.normal(size=n // 10 + 1) * 2.0, 10)[:n][None]
    r = (0.3 * np.sin(np.arange(n) * 0.02))[None]
    on = (np.arange(n) >= 50).astype(float)[None]
    return d, r, on


def _run(sim: ca.Function, loop: ClosedLoop, n: int = N) -> list[np.ndarray]:
    return [np.array(v) for v in sim(loop.x0, *_inputs(n))]


def _fresh(build: Callable[[], ca.Function]) -> ca.Function:
    with reuse.uncached():
        return build()


@pytest.fixture(autouse=True)
def _empty_cache() -> Iterator[None]:
    reuse.clear()
    yield
    reuse.clear()


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b, strict=True)
    )


@pytest.mark.parametrize("kind", ["rk4", "cvodes", "summary"])
def test_a_reused_simulator_gives_the_bits_of_a_fresh_build(kind: str) -> None:
    builders = {
        "rk4": lambda loop: rk4_simulator(loop, dt=DT, n_steps=N),
        "cvodes": lambda loop: cvodes_simulator(loop, dt=DT, n_steps=N),
        "summary": lambda loop: rk4_summary_simulator(loop, dt=DT, n_steps=N),
    }
    build = builders[kind]
    loop = _loop()
    fresh = _fresh(lambda: build(loop))
    assert reuse.stats() == {"hits": 0, "misses": 0, "entries": 0}  # uncached stores nothing
    first = build(loop)
    again = build(_loop())  # a separately built, identical loop: the same entry
    assert again is first and first is not fresh
    assert reuse.stats() == {"hits": 1, "misses": 1, "entries": 1}
    args = (loop.x0, *_inputs()) if kind != "summary" else (loop.x0, *_inputs(), _inputs()[2])
    outs = [[np.array(v) for v in f(*args)] for f in (fresh, first, again)]
    assert _same(outs[0], outs[1]) and _same(outs[0], outs[2])
    assert np.all(np.isfinite(outs[0][0]))


def test_a_different_dt_n_steps_or_loop_is_built_anew() -> None:
    loop = _loop()
    base = _run(rk4_simulator(loop, dt=DT, n_steps=N), loop)
    # dt: a stale hit would return the trajectory at 1 ms
    half = _run(rk4_simulator(loop, dt=DT / 2, n_steps=N), loop)
    assert _same(half, _run(_fresh(lambda: rk4_simulator(loop, dt=DT / 2, n_steps=N)), loop))
    assert not np.array_equal(half[0], base[0])
    # n_steps: one step more, the first N steps as before
    longer = rk4_simulator(loop, dt=DT, n_steps=N + 1)
    assert longer.size2_out(0) == N + 1
    assert np.array_equal(_run(longer, loop, N + 1)[0][:, :N], base[0])
    # a parameter of the loop (the SMC gain)
    other = _loop(eta=4.0)
    assert _same(
        _run(rk4_simulator(other, dt=DT, n_steps=N), other),
        _run(_fresh(lambda: rk4_simulator(other, dt=DT, n_steps=N)), other),
    )
    assert not np.array_equal(_run(rk4_simulator(other, dt=DT, n_steps=N), other)[0], base[0])
    assert reuse.stats()["misses"] == 4
    # the key tells apart values one bit apart, and the kinds of simulator
    ulp = float(np.nextafter(2.0, 3.0))
    assert reuse.loop_key(_loop(ulp)) != reuse.loop_key(loop)
    assert reuse.key("rk4", loop, dt=DT) != reuse.key("rk4", loop, dt=float(np.nextafter(DT, 1)))
    assert reuse.key("rk4", loop, dt=DT) != reuse.key("cvodes", loop, dt=DT)


def test_cvodes_options_are_part_of_the_key(monkeypatch: pytest.MonkeyPatch) -> None:
    # one step limit for all tolerances, so that it cannot stand in for them in the key
    monkeypatch.setattr(integrators, "cvodes_step_limit", lambda dt, rtol, atol: 2000)
    loop = _loop()
    base = _run(cvodes_simulator(loop, dt=DT, n_steps=N), loop)
    for option in ({"rtol": 1e-6}, {"atol": 1e-6}):
        loose = _run(cvodes_simulator(loop, dt=DT, n_steps=N, **option), loop)
        fresh = _fresh(lambda: cvodes_simulator(loop, dt=DT, n_steps=N, **option))  # noqa: B023
        assert _same(loose, _run(fresh, loop)) and not np.array_equal(loose[0], base[0])
    # a threshold below the initial state's size: every step returns NaN
    capped = _run(cvodes_simulator(loop, dt=DT, n_steps=N, divergence_threshold=1e-3), loop)
    assert np.all(np.isfinite(base[0])) and np.all(np.isnan(capped[0]))
    assert reuse.stats() == {"hits": 0, "misses": 4, "entries": 4}
    # the step limit itself: 3 internal steps cannot cover 1 ms of this loop
    monkeypatch.setattr(integrators, "cvodes_step_limit", lambda dt, rtol, atol: 3)
    with pytest.raises(RuntimeError, match="CV_TOO_MUCH_WORK"):
        cvodes_simulator(loop, dt=DT, n_steps=N)(loop.x0, *_inputs())


@pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")
def test_compiled_simulators_are_keyed_by_their_derivatives_and_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "a"))
    loop = build_closed_loop(STUDY, controller="open_loop", plant=_plant())  # quick to compile
    plain = rk4_simulator(loop, dt=DT, n_steps=N, jit=True, jit_derivatives=False)
    assert jit.last_status() == "compiled"
    assert rk4_simulator(loop, dt=DT, n_steps=N, jit=True, jit_derivatives=False) is plain
    assert jit.last_status() == "cached"
    # with derivatives: gradients work (the library without them has none) and match the VM's
    ds = ca.MX.sym("d", 1, N)
    d = _inputs()[0]
    grads = []
    for f in (
        rk4_simulator(loop, dt=DT, n_steps=N, jit=True),
        rk4_simulator(loop, dt=DT, n_steps=N),
    ):
        cost = ca.sumsqr(f(loop.x0, ds, 0.0, 1.0)[3])
        grads.append(np.array(ca.Function("g", [ds], [ca.gradient(cost, ds)])(d)))
    assert np.allclose(grads[0], grads[1], rtol=1e-10, atol=1e-300)
    # another library folder: built (and written) there
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "b"))
    assert rk4_simulator(loop, dt=DT, n_steps=N, jit=True, jit_derivatives=False) is not plain
    assert jit.last_status() == "compiled"
    assert len(list((tmp_path / "b" / "jit").glob("*.so"))) == 1


def test_the_cache_keeps_the_most_recently_used_entries(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(reuse, "MAX_ENTRIES", 2)
    loop = _loop()
    sims = {n: rk4_simulator(loop, dt=DT, n_steps=n) for n in (10, 11)}
    assert rk4_simulator(loop, dt=DT, n_steps=10) is sims[10]  # 10 is now the most recent
    rk4_simulator(loop, dt=DT, n_steps=12)  # evicts 11, the least recently used
    assert reuse.stats() == {"hits": 1, "misses": 3, "entries": 2}
    assert rk4_simulator(loop, dt=DT, n_steps=10) is sims[10]
    assert rk4_simulator(loop, dt=DT, n_steps=11) is not sims[11]  # built anew


def _in_worker(eta: float) -> tuple[list[np.ndarray], dict[str, int]]:
    """A pool task: simulate with what the worker holds (inherited from the parent on fork)."""
    loop = _loop(eta)
    before = reuse.stats()
    outs = _run(rk4_simulator(loop, dt=DT, n_steps=N), loop)
    after = reuse.stats()
    return outs, {k: after[k] - before[k] for k in ("hits", "misses")}


def test_forked_workers_reuse_the_parents_entries_with_the_same_numbers() -> None:
    loop = _loop()
    parent = _run(rk4_simulator(loop, dt=DT, n_steps=N), loop)
    batch = run_tasks(_in_worker, [2.0, 4.0], workers=2, quiet=True)
    (same, used), (other, built) = batch.results
    assert used == {"hits": 1, "misses": 0} and _same(same, parent)
    assert built == {"hits": 0, "misses": 1}
    four = _loop(4.0)
    assert _same(other, _run(_fresh(lambda: rk4_simulator(four, dt=DT, n_steps=N)), four))


def _child_builds(send: Any) -> None:
    loop = _loop()
    send.send(_run(rk4_simulator(loop, dt=DT, n_steps=N), loop)[3].tolist())


def test_a_fork_while_the_lock_is_held_does_not_block_the_child() -> None:
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    with reuse._STATE["lock"]:  # another thread of the parent inside the cache
        child = context.Process(target=_child_builds, args=(send,))
        child.start()
    try:
        assert receive.poll(60), "the forked child waited for the parent's lock"
        tip = np.array(receive.recv())
    finally:
        child.join(10)
        if child.is_alive():
            child.terminate()
            child.join()
    loop = _loop()
    assert np.array_equal(tip, _run(rk4_simulator(loop, dt=DT, n_steps=N), loop)[3])
