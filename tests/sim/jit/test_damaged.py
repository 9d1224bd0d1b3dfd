"""A damaged or unwritable JIT cache: rebuilt (or bypassed) with one warning, same results.

Each case runs a short compiled simulation in a fresh process against a copy of a clean cache
that is then damaged, so that a crash (a truncated library used to end the process with a bus
error) fails the test instead of killing pytest. The result must be bit for bit the clean
cache's, with exactly one :class:`~workbench.errors.WorkbenchWarning`.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from workbench.sim.jit import compile as jit

pytestmark = [
    pytest.mark.skipif(jit.compiler() is None, reason="no C compiler"),
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="flock, tmpfs"),
]

ROOT = Path(__file__).resolve().parents[3]

# A 2 s run of fig2 with mrac_smc, compiled (the study's default): its outputs' digest, the
# JIT status and the workbench warnings it raised.
SCRIPT = r"""
import hashlib, json, warnings
import numpy as np
from workbench.errors import WorkbenchWarning
from workbench.sim.jit import compile as jit
from workbench.sim.simulate import simulate_scenario
from workbench.study.model import load_study, with_overrides

study = with_overrides(
    load_study(), {"scenarios.fig2.duration": 2.0, "scenarios.fig2.control_on": 0.5}
)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    tr = simulate_scenario(study, "fig2", "mrac_smc")
h = hashlib.sha256()
for a in (tr.t, tr.y, tr.u, tr.theta):
    h.update(np.ascontiguousarray(a).tobytes())
print(json.dumps({
    "digest": h.hexdigest(),
    "status": jit.last_status(),
    "warnings": [str(w.message) for w in caught if issubclass(w.category, WorkbenchWarning)],
}))
"""


def _simulate(cache: Path) -> dict[str, Any]:
    env = {**os.environ, "WORKBENCH_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    env.pop("WORKBENCH_CACHE_MAX_MB", None)
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    return json.loads(proc.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """A cache holding the simulation's library, and the result computed with it."""
    cache = tmp_path_factory.mktemp("clean")
    first = _simulate(cache)
    assert first["status"] == "compiled" and first["warnings"] == []
    again = _simulate(cache)
    assert again["status"] == "cached" and again["warnings"] == []
    assert again["digest"] == first["digest"]  # a cache hit: bit for bit the same
    return cache, first


def _library(cache: Path) -> Path:
    (lib,) = (cache / "jit").glob("rk4_loop_*.so")
    return lib


def _truncate(lib: Path) -> None:
    data = lib.read_bytes()
    lib.write_bytes(data[: len(data) // 3])


def _random_bytes(lib: Path) -> None:
    lib.write_bytes(os.urandom(lib.stat().st_size))


def _other_key(lib: Path) -> None:
    """Library and record of another Function, put under this one's name."""
    other = lib.parent.parent / "other"
    env = {**os.environ, "WORKBENCH_CACHE": str(other), "PYTHONPATH": str(ROOT)}
    code = (
        "import casadi as ca; from workbench.sim.jit import compile as jit; x = ca.SX.sym('x');"
        "jit.compiled(ca.Function('other', [x], [x + 1]), derivatives=False)"
    )
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=300)
    (built,) = (other / "jit").glob("other_*.so")
    shutil.copyfile(built, lib)
    shutil.copyfile(jit.record_path(built), jit.record_path(lib))


def _no_record(lib: Path) -> None:
    jit.record_path(lib).unlink()


def _other_machine(lib: Path) -> None:
    path = jit.record_path(lib)
    record = json.loads(path.read_text())
    record["build"]["machine"] = "another-cpu"
    path.write_text(json.dumps(record))


def _index_entry(lib: Path) -> None:
    """The index entry naming the library, cut short (not the library itself)."""
    (entry,) = lib.parent.glob("rk4_loop_*.key")
    entry.write_text(entry.read_text()[:20])


DAMAGE: dict[str, Callable[[Path], None]] = {
    "truncated": _truncate,
    "random bytes of the right size": _random_bytes,
    "a library from another key": _other_key,
    "no digest record": _no_record,
    "built for another machine": _other_machine,
    "a damaged index entry": _index_entry,
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_library_is_rebuilt_with_one_warning(
    clean: tuple[Path, dict[str, Any]], tmp_path: Path, damage: str
) -> None:
    source, expected = clean
    cache = tmp_path / "cache"
    shutil.copytree(source, cache)
    lib = _library(cache)
    DAMAGE[damage](lib)
    got = _simulate(cache)
    assert got["digest"] == expected["digest"]
    assert len(got["warnings"]) == 1, got["warnings"]
    assert "rebuilding" in got["warnings"][0]
    if damage == "a damaged index entry":  # the library itself is intact: found, not compiled
        assert ".key" in got["warnings"][0] and got["status"] == "cached"
    else:
        assert lib.name in got["warnings"][0] and got["status"] == "compiled"
    assert jit.verify(lib) is None  # rebuilt, with a record that holds
    again = _simulate(cache)  # and used from then on, silently
    assert again["warnings"] == [] and again["status"] == "cached"
    assert again["digest"] == expected["digest"]


@pytest.fixture
def mounted(tmp_path: Path) -> Iterator[Callable[[str], Path]]:
    """Mount a tmpfs with the given options (root only; skips where mounting fails)."""
    points: list[Path] = []

    def mount(options: str) -> Path:
        point = tmp_path / f"mnt{len(points)}"
        point.mkdir()
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True
        )
        if done.returncode != 0:
            pytest.skip("cannot mount a tmpfs here")
        points.append(point)
        return point

    yield mount
    for point in points:
        subprocess.run(["umount", str(point)], capture_output=True)


def _read_only_folder(tmp_path: Path, mounted: Callable[[str], Path]) -> Path:
    if os.geteuid() == 0:  # root writes through file modes
        return mounted("ro,size=64k")
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    return folder


@pytest.mark.parametrize("kind", ["read-only", "full"])
def test_an_unwritable_cache_folder_compiles_elsewhere_with_one_warning(
    clean: tuple[Path, dict[str, Any]],
    tmp_path: Path,
    mounted: Callable[[str], Path],
    kind: str,
) -> None:
    _, expected = clean
    if kind == "read-only":
        cache = _read_only_folder(tmp_path, mounted)
    else:
        if os.geteuid() != 0:
            pytest.skip("a full folder needs a small tmpfs (root)")
        cache = mounted("size=16k")
    try:
        got = _simulate(cache)
    finally:
        if kind == "read-only" and os.geteuid() != 0:
            cache.chmod(0o755)
    assert got["digest"] == expected["digest"]
    assert len(got["warnings"]) == 1, got["warnings"]
    assert "temporary folder" in got["warnings"][0]
    assert got["status"] == "compiled"
    assert not list(cache.rglob("*.so"))
