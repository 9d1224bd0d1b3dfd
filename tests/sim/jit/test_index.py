"""Compiled simulators found by what they are built from: loaded without building, never stale."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from workbench.control.loop import ClosedLoop, build_closed_loop
from workbench.plant.model import modal_plant
from workbench.sim import integrators, reuse
from workbench.sim.integrators import rk4_simulator
from workbench.sim.jit import compile as jit
from workbench.sim.jit import index as jit_index
from workbench.study.model import load_study

pytestmark = pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")

DT, N = 1e-3, 200


def _loop() -> ClosedLoop:
    plant = modal_plant(
        name="design",
        omegas=np.array([9.0]),
        zetas=np.array([0.01]),
        b_modal=np.array([1.5]),
        c_modal=np.array([0.8]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )
    return build_closed_loop(load_study(), controller="fixed", plant=plant)  # quick to compile


@pytest.fixture()
def builds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[list[int]]:
    """A fresh library folder; counts the ``mapaccum`` builds (one per simulator built)."""
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path))
    count: list[int] = []
    accumulate = integrators._accumulate

    def counting(*args: object, **kwargs: object) -> object:
        count.append(1)
        return accumulate(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(integrators, "_accumulate", counting)
    reuse.clear()
    yield count
    reuse.clear()


def _tip(loop: ClosedLoop, n: int = N, **options: object) -> np.ndarray:
    sim = rk4_simulator(loop, dt=DT, n_steps=n, jit=True, jit_derivatives=False, **options)
    d = np.sin(np.arange(n) * 0.05)[None]
    return np.array(sim(loop.x0, d, 0.0, (np.arange(n) >= 20)[None] * 1.0)[3])


def _entries(tmp_path: Path) -> list[Path]:
    return sorted((tmp_path / "jit").glob("*.key"))


def test_another_process_loads_the_library_without_building_the_simulator(
    builds: list[int], tmp_path: Path
) -> None:
    loop = _loop()
    first = _tip(loop)
    assert jit.last_status() == "compiled" and len(builds) == 1
    assert len(_entries(tmp_path)) == 1
    reuse.clear()  # what a new process holds
    again = _tip(_loop())
    assert jit.last_status() == "cached" and len(builds) == 1  # loaded, not built
    assert np.array_equal(again, first)
    with reuse.uncached():  # built afresh: the index is not consulted
        assert np.array_equal(_tip(loop), first) and len(builds) == 2
    with reuse.uncached():  # the VM gives the same bits as the compiled library
        vm = rk4_simulator(loop, dt=DT, n_steps=N)
    d = np.sin(np.arange(N) * 0.05)[None]
    assert np.array_equal(np.array(vm(loop.x0, d, 0.0, (np.arange(N) >= 20)[None] * 1.0)[3]), first)
    # another length is another simulator: built and indexed beside the first
    reuse.clear()
    assert _tip(loop, N + 1).shape == (1, N + 1)
    assert len(builds) == 4 and len(_entries(tmp_path)) == 2  # (and one for the VM above)


def test_an_entry_is_ignored_when_its_library_is_gone_or_it_is_unreadable(
    builds: list[int], tmp_path: Path
) -> None:
    loop = _loop()
    first = _tip(loop)
    (entry,) = _entries(tmp_path)
    library = tmp_path / "jit" / json.loads(entry.read_text())["library"]
    library.unlink()
    reuse.clear()
    assert np.array_equal(_tip(loop), first) and len(builds) == 2  # built and compiled anew
    assert jit.last_status() == "compiled" and library.is_file()
    entry.write_text("{not json")
    reuse.clear()
    assert np.array_equal(_tip(loop), first) and len(builds) == 3
    assert json.loads(entry.read_text())["library"] == library.name  # rewritten
    # pruning drops entries whose library is gone, and keeps the others
    library.unlink()
    jit.prune(tmp_path / "jit", cap_bytes=10**12)
    assert _entries(tmp_path) == []


def test_code_that_builds_differently_does_not_take_the_entry(
    builds: list[int], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    loop = _loop()
    first = _tip(loop)
    monkeypatch.setattr(integrators, "_builder_version", lambda: "another version")
    reuse.clear()
    assert np.array_equal(_tip(loop), first) and len(builds) == 2
    assert len(_entries(tmp_path)) == 2
    # the entry's digest adds the derivatives flag and the compiler to the caller's key
    digests = {jit_index.digest("k", d, cc) for d in (True, False) for cc in ("/a/cc", "/b/cc")}
    assert len(digests) == 4
