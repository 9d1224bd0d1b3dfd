"""The JIT cache is capped: least recently used libraries go first, recent ones never."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import casadi as ca
import pytest

from workbench.errors import ParameterError
from workbench.sim.jit import compile as jit

HOUR = 3600.0


def _fake_library(folder: Path, name: str, size: int, age_s: float) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    lib = folder / f"{name}.so"
    lib.write_bytes(b"\0" * size)
    stamp = time.time() - age_s
    os.utime(lib, (stamp, stamp))
    return lib


def test_prune_removes_oldest_until_under_the_cap_and_keeps_recent(tmp_path: Path) -> None:
    folder = tmp_path / "jit"
    old = _fake_library(folder, "old", 4000, 3 * HOUR)
    older = _fake_library(folder, "older", 4000, 5 * HOUR)
    middle = _fake_library(folder, "middle", 4000, 2 * HOUR)
    fresh = _fake_library(folder, "fresh", 4000, 1.0)  # in use: inside the grace period
    removed = jit.prune(folder, cap_bytes=9000)
    # 16000 bytes: drop the two oldest (older, then old) to reach 8000 <= 9000
    assert removed == [older, old]
    assert middle.exists() and fresh.exists()
    # a cap below the fresh library alone still keeps it (and drops everything else)
    assert jit.prune(folder, cap_bytes=0) == [middle]
    assert fresh.exists()


def test_cap_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(jit.CAP_ENV, raising=False)
    assert jit.cache_cap_bytes() == int(jit.DEFAULT_CAP_MB * 1e6)
    monkeypatch.setenv(jit.CAP_ENV, "0.5")
    assert jit.cache_cap_bytes() == 500_000
    for bad in ("lots", "-1", "inf"):
        monkeypatch.setenv(jit.CAP_ENV, bad)
        with pytest.raises(ParameterError, match=f"{jit.CAP_ENV} must be a number"):
            jit.cache_cap_bytes()


@pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")
def test_writing_a_library_prunes_with_a_tiny_cap_and_a_hit_refreshes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    monkeypatch.setenv(jit.CAP_ENV, "0.001")  # 1 kB: below any compiled library
    folder = tmp_path / "jit"
    stale = _fake_library(folder, "stale_0123", 2000, 10 * HOUR)
    x = ca.SX.sym("x")
    f = jit.compiled(ca.Function("cache_probe", [x], [x**2 + 1]), derivatives=False)
    assert jit.last_status() == "compiled"
    assert float(f(3.0)) == 10.0
    assert not stale.exists()  # pruned on write
    (built,) = list(folder.glob("cache_probe_*.so"))  # the new one is in use: kept
    stamp = time.time() - 2 * HOUR
    os.utime(built, (stamp, stamp))
    jit.compiled(ca.Function("cache_probe", [x], [x**2 + 1]), derivatives=False)
    assert jit.last_status() == "cached"
    assert built.stat().st_mtime > time.time() - 60  # the hit made it the most recent
    assert jit.prune(folder) == []  # recently used: kept despite the cap


def test_the_library_flags_give_the_bits_of_o3_values_and_derivatives(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``FLAGS`` (-Og) against ``-O3`` on an RK4 simulator of the paper's loop, with its
    derivatives: IEEE arithmetic at both levels, so every output is the same double."""
    import numpy as np

    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for
    from workbench.sim.integrators import rk4_simulator
    from workbench.study.model import load_study

    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    assert "-Og" in jit.FLAGS and jit.LOOP_FLAGS == ("-O3",)
    study = load_study()
    loop = build_closed_loop(study, controller="mrac_smc", plant=plant_for(study, "design"))
    f = rk4_simulator(loop, dt=1e-3, n_steps=300)
    cc = jit.compiler()
    if cc is None:
        pytest.skip("no C compiler")
    gen = ca.CodeGenerator(f"{f.name()}.c", {"with_header": False})
    for g in (f, f.forward(1), f.reverse(1)):
        gen.add(g)
    source = gen.dump()
    low = jit.library_from_source(f.name(), source, cc)
    high = jit.library_from_source(f.name(), source, cc, ("-O3",))
    assert low is not None and high is not None and low != high
    rng = np.random.default_rng(3)
    x0 = np.asarray(loop.x0, float)
    d, r, on = rng.uniform(-1, 1, (1, 300)), np.zeros((1, 300)), np.ones((1, 300))
    seeds = [ca.DM(rng.standard_normal(f.size_out(i))) for i in range(f.n_out())]
    answers = []
    for library in (low, high):
        g = ca.external(f.name(), str(library))
        outs = g(x0, d, r, on)
        rev = g.reverse(1)(x0, d, r, on, *outs, *seeds)
        fwd = g.forward(1)(x0, d, r, on, *outs, x0, d, r, on)
        answers.append([np.array(v) for v in (*outs, *rev, *fwd)])
    assert all(np.array_equal(a, b) for a, b in zip(*answers, strict=True))
    assert np.allclose(answers[0][0], np.array(f(x0, d, r, on)[0]), rtol=1e-12, atol=1e-15)


def test_a_one_run_scan_is_built_with_the_plain_flags_and_the_lanes_with_o3(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The one-run scan (a design candidate's control effort) is compiled with FLAGS alone,
    the lockstep lanes (Monte Carlo batches) with LOOP_FLAGS too (see LOOP_FLAGS)."""
    from workbench.control.loop import build_closed_loop
    from workbench.plant.from_study import plant_for
    from workbench.sim.integrators import rk4_summary_lanes, rk4_summary_simulator
    from workbench.study.model import load_study

    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    built: list[tuple[str, tuple[str, ...]]] = []
    real = jit.library_from_source

    def recording(name: str, source: str, cc: str, extra: tuple[str, ...] = ()) -> Any:
        built.append((name, tuple(extra)))
        return real(name, source, cc, extra)

    monkeypatch.setattr(jit, "library_from_source", recording)
    study = load_study()
    loop = build_closed_loop(study, controller="mrac_smc", plant=plant_for(study, "design"))
    assert rk4_summary_simulator(loop, dt=1e-3, n_steps=40, jit=True) is not None
    assert rk4_summary_lanes(loop, dt=1e-3, n_steps=40, lanes=2) is not None
    extras = dict(built)
    lanes = [n for n in extras if n.endswith("_x2")]
    scans = [n for n in extras if n.startswith("rk4sum_") and n not in lanes]
    assert scans and lanes, built
    assert all(extras[n] == () for n in scans)
    assert all("-O3" in extras[n] for n in lanes)


@pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")
def test_a_library_with_derivatives_carries_the_reverse_one_and_gradients_match_the_vm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With derivatives, the C code holds the Function and its reverse derivative only (the
    searches' adjoint gradients; no forward one, see :func:`jit.compiled`); the compiled
    gradient, and a forward derivative CasADi builds from the reverse one, are the VM's."""
    import numpy as np

    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    sources: list[str] = []
    build = jit.library_from_source

    def keep(name: str, source: str, cc: str, *args: Any) -> Any:
        sources.append(source)
        return build(name, source, cc, *args)

    monkeypatch.setattr(jit, "library_from_source", keep)
    x = ca.MX.sym("x", 3)
    f = ca.Function("rev_probe", [x], [ca.vertcat(ca.sin(x).T @ x, ca.exp(x[0]) * x[1])])
    g = jit.compiled(f, derivatives=True)
    assert jit.last_status() == "compiled" and len(sources) == 1
    assert f"{f.reverse(1).name()}(" in sources[0]
    assert f.forward(1).name() not in sources[0]
    X = ca.MX.sym("X", 3)
    point, seed = ca.DM([0.3, -1.2, 2.0]), ca.DM([1.0, 0.5, -2.0])
    answers = []
    for h in (g, f):
        grad = ca.Function("grad", [X], [ca.gradient(h(X)[0] + 3 * h(X)[1], X)])(point)
        fwd = ca.Function("fwd", [X], [ca.jtimes(h(X), X, seed)])(point)
        answers.append((np.array(grad), np.array(fwd)))
    for compiled_value, vm_value in zip(answers[0], answers[1], strict=True):
        assert np.allclose(compiled_value, vm_value, rtol=1e-13, atol=1e-15)
