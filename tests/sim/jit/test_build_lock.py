"""Processes that miss the same library at once compile it once; other keys build side by side."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from workbench.sim.jit import compile as jit

pytestmark = pytest.mark.skipif(jit.compiler() is None, reason="no C compiler")

SOURCE = "double twice(double x) { return 2 * x; } /* %s */\n"

#: One process: look the library of SOURCE % tag up (compiling it on a miss) and print its path.
CHILD = """
import sys
from workbench.sim.jit import compile as jit
print(jit.library_from_source("twice", sys.argv[1], jit.compiler()))
"""


def _slow_compiler(tmp_path: Path) -> tuple[Path, Path]:
    """A compiler that logs each compilation (``-o`` given) and takes a second over it, so
    that two processes started together both miss."""
    log = tmp_path / "compilations.log"
    cc = tmp_path / "slowcc"
    real = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    cc.write_text(
        "#!/bin/sh\n"
        f'case " $* " in *" -o "*) echo "$*" >> "{log}"; sleep 1;; esac\n'
        f'exec "{real}" "$@"\n'
    )
    cc.chmod(0o755)
    return cc, log


def _start(tag: str, cc: Path, cache: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "CC": str(cc), "WORKBENCH_CACHE": str(cache)}
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, SOURCE % tag], env=env, stdout=subprocess.PIPE, text=True
    )


def test_two_processes_missing_one_library_compile_it_once(tmp_path: Path) -> None:
    cc, log = _slow_compiler(tmp_path)
    procs = [_start("same", cc, tmp_path / "cache") for _ in range(2)]
    paths = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert paths[0] == paths[1] and paths[0].endswith(".so")
    assert len(log.read_text().splitlines()) == 1
    assert jit.verify(Path(paths[0]), str(cc)) is None


#: One process: take the build lock of the key argv[2] in the folder argv[1], then exit.
LOCKER = """
import sys
from pathlib import Path
from workbench.sim.jit import compile as jit
with jit.building(Path(sys.argv[1]), sys.argv[2]):
    pass
"""


def test_a_build_lock_holds_its_own_key_only(tmp_path: Path) -> None:
    folder = tmp_path / "jit"
    with jit.building(folder, "aaaa"):
        other = subprocess.Popen([sys.executable, "-c", LOCKER, str(folder), "bbbb"])
        same = subprocess.Popen([sys.executable, "-c", LOCKER, str(folder), "aaaa"])
        assert other.wait(timeout=120) == 0  # another key: not held up
        time.sleep(0.5)
        assert same.poll() is None  # the same key: waits while this process builds
    assert same.wait(timeout=120) == 0


def test_prune_deletes_build_locks_older_than_a_day_only(tmp_path: Path) -> None:
    folder = tmp_path / "jit"
    (folder / jit.LOCKS).mkdir(parents=True)
    old, new = folder / jit.LOCKS / "0123", folder / jit.LOCKS / "4567"
    old.touch()
    new.touch()
    stamp = time.time() - jit.LOCK_KEPT_S - 60
    os.utime(old, (stamp, stamp))
    jit.prune(folder, cap_bytes=10**9)
    assert not old.exists() and new.exists()


#: One process: the compiled Function of an index key, whose build is logged and takes a second.
INDEXED = """
import sys, time
import casadi as ca
from workbench.sim.jit.index import compiled_known

def build():
    with open(sys.argv[1], "a") as log:
        log.write("built\\n")
    time.sleep(1)
    x = ca.SX.sym("x")
    return ca.Function("thrice", [x], [3 * x])

f = compiled_known("thrice", "thrice-key-v1", build, derivatives=False)
print(float(f(2.0)))
"""


def test_two_processes_missing_one_index_entry_build_its_function_once(tmp_path: Path) -> None:
    log = tmp_path / "builds.log"
    env = {**os.environ, "WORKBENCH_CACHE": str(tmp_path / "cache")}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", INDEXED, str(log)], env=env, stdout=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert outs == ["6.0", "6.0"]
    assert log.read_text().splitlines() == ["built"]
