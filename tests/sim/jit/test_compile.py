"""The JIT cache is capped: least recently used libraries go first, recent ones never."""

from __future__ import annotations

import os
import time
from pathlib import Path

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
