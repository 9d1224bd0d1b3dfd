"""Certificates shared by the steps of one run (computed once per key), and the persistent,
content-keyed certificate cache beneath it (verified before use, capped, never fatal)."""

from __future__ import annotations

import multiprocessing
import os
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from workbench.pipeline import shared
from workbench.worstcase.certify import dispatch as certify
from workbench.worstcase.certify.certificate import BoundCertificate


@pytest.fixture(autouse=True)
def _own_cache(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """A private cache folder per test, the persistent certificate cache off unless a test
    turns it on (the run-folder tests count computations), and no warning already given."""
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("WORKBENCH_CACHE_MAX_MB", "0")
    monkeypatch.setattr(shared, "_WARNED", set())
    return tmp_path / "cache" / shared.CACHE_SUBDIR


def _problem(dbar: float = 1.0, controller: str = "mrac_smc") -> Any:
    return SimpleNamespace(
        controller=controller,
        objective="peak",
        plant_name="design",
        dbar=dbar,
        horizon=20.0,
        drift_from="theta_star",
    )


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """certify_bound replaced by a fake that leaves one file per computation in a folder."""
    marks = tmp_path / "marks"
    marks.mkdir()

    def fake(problem: Any) -> BoundCertificate:
        (marks / f"{os.getpid()}-{len(list(marks.iterdir()))}").touch()
        return BoundCertificate(
            bound=2.0 * problem.dbar,
            certified=True,
            method="fake",
            arrays={"P": np.eye(2) * problem.dbar},
        )

    monkeypatch.setattr(certify, "certify_bound", fake)
    return marks


def test_outside_a_run_every_call_computes(counted: Path) -> None:
    assert os.environ.get(shared.ENV) is None
    for _ in range(2):
        assert shared.certify_shared("abc", _problem()).bound == 2.0
    assert len(list(counted.iterdir())) == 2


def test_in_a_run_a_key_is_computed_once_and_the_folder_goes(counted: Path, tmp_path: Path) -> None:
    folder = tmp_path / "results" / ".certificates"
    with shared.run_folder(folder):
        first = shared.certify_shared("abc", _problem())
        again = shared.certify_shared("abc", _problem())
        assert again.bound == first.bound == 2.0 and np.array_equal(again.arrays["P"], np.eye(2))
        assert len(list(counted.iterdir())) == 1
        # another dbar, controller or study is another computation
        assert shared.certify_shared("abc", _problem(dbar=0.5)).bound == 1.0
        shared.certify_shared("abc", _problem(controller="mrac"))
        shared.certify_shared("other-study", _problem())
        assert len(list(counted.iterdir())) == 4
    assert not folder.exists() and os.environ.get(shared.ENV) is None
    with shared.run_folder(folder):  # the next run starts empty: nothing shared across runs
        shared.certify_shared("abc", _problem())
    assert len(list(counted.iterdir())) == 5


def _child(queue: Any) -> None:
    queue.put(shared.certify_shared("abc", _problem()).bound)


def test_concurrent_steps_share_one_computation(counted: Path, tmp_path: Path) -> None:
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    with shared.run_folder(tmp_path / "certs"):
        workers = [context.Process(target=_child, args=(queue,)) for _ in range(3)]
        for w in workers:
            w.start()
        got = [queue.get(timeout=60) for _ in workers]
        for w in workers:
            w.join(timeout=60)
    assert got == [2.0, 2.0, 2.0] and len(list(counted.iterdir())) == 1


def test_key_names_the_code_version(monkeypatch: pytest.MonkeyPatch) -> None:
    from workbench.results import store

    before = shared.certificate_key("abc", _problem())
    monkeypatch.setattr(store, "code_version", lambda: "another-code")
    assert shared.certificate_key("abc", _problem()) != before


def test_try_returns_none_while_another_step_computes(counted: Path, tmp_path: Path) -> None:
    import fcntl

    with shared.run_folder(tmp_path / "certs") as folder:
        key = shared.certificate_key("abc", _problem())
        with open(folder / f"{key}.lock", "a+") as held:  # as a step computing it holds it
            fcntl.flock(held, fcntl.LOCK_EX)
            assert shared.try_certify_shared("abc", _problem()) is None
            assert shared.try_certify_shared("abc", _problem(dbar=2.0)) is not None  # other key
            fcntl.flock(held, fcntl.LOCK_UN)
        assert shared.try_certify_shared("abc", _problem()) is not None
    assert len(list(counted.iterdir())) == 2
    assert shared.try_certify_shared("abc", _problem()) is not None  # outside a run: computes


def test_the_runs_worstcase_search_step_shares_its_certificate(
    counted: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The search computes through the certify it is given; the run's step gives the shared one."""
    from workbench.pipeline.run import worstcase_search
    from workbench.results.record import Result
    from workbench.study.model import load_study
    from workbench.worstcase.search import driver

    def search(*, study: Any, controller: str, objective: str, certify: Any) -> Result:
        bounds = [certify(_problem(controller=controller)).bound for _ in range(2)]
        return Result.create("worstcase", {"bounds": bounds, "objective": objective})

    monkeypatch.setattr(driver, "search_worst_case", search)
    study = load_study()
    with shared.run_folder(tmp_path / ".certificates"):
        result = worstcase_search(study=study, controller="mrac_smc", objective="peak")
        worstcase_search(study=study, controller="mrac_smc", objective="peak")
    assert result.data["bounds"] == [2.0, 2.0] and len(list(counted.iterdir())) == 1


@pytest.mark.parametrize("damage", ["truncated", "flipped byte", "garbage", "empty"])
def test_a_damaged_entry_is_recomputed_with_one_warning(
    counted: Path, tmp_path: Path, damage: str
) -> None:
    import warnings

    from workbench.errors import WorkbenchWarning

    with shared.run_folder(tmp_path / "certs") as folder:
        first = shared.certify_shared("abc", _problem())
        (entry,) = folder.glob("*.pickle")
        data = entry.read_bytes()
        if damage == "truncated":
            entry.write_bytes(data[: len(data) // 2])
        elif damage == "flipped byte":  # still a loadable pickle, but not what was written
            at = data.index(b"\n") + len(data) // 2
            entry.write_bytes(data[:at] + bytes([data[at] ^ 1]) + data[at + 1 :])
        elif damage == "garbage":
            entry.write_bytes(os.urandom(len(data)))
        else:
            entry.write_bytes(b"")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            again = shared.certify_shared("abc", _problem())
        ours = [w for w in caught if issubclass(w.category, WorkbenchWarning)]
        assert len(ours) == 1 and "damaged; recomputing" in str(ours[0].message)
        assert len(list(counted.iterdir())) == 2  # computed again
        assert again.bound == first.bound and np.array_equal(again.arrays["P"], first.arrays["P"])
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the rewritten entry is read back silently
            assert shared.certify_shared("abc", _problem()).bound == first.bound
        assert len(list(counted.iterdir())) == 2


# ------------------------------------------------------------------ the persistent cache


@pytest.fixture
def cache(monkeypatch: pytest.MonkeyPatch, _own_cache: Path) -> Path:
    monkeypatch.setenv("WORKBENCH_CACHE_MAX_MB", "50")
    return _own_cache


def _ours(caught: list[Any]) -> list[str]:
    from workbench.errors import WorkbenchWarning

    return [str(w.message) for w in caught if issubclass(w.category, WorkbenchWarning)]


def test_a_hit_across_runs_gives_the_identical_certificate(counted: Path, cache: Path) -> None:
    import pickle

    first = shared.certify_shared("abc", _problem())
    (entry,) = cache.glob(f"*{shared.SUFFIX}")
    assert entry.name == f"{shared.persistent_key(_problem())}{shared.SUFFIX}"
    again = shared.certify_shared("abc", _problem())  # outside a run
    with shared.run_folder(cache.parent / "run"):  # a run: its folder starts empty, the cache not
        inside = shared.certify_shared("abc", _problem())
    assert len(list(counted.iterdir())) == 1
    assert pickle.dumps(again) == pickle.dumps(first) == pickle.dumps(inside)
    # the same numbers from another study are the same certificate; other numbers are not
    assert shared.certify_shared("another-study", _problem()).bound == 2.0
    assert len(list(counted.iterdir())) == 1
    assert shared.certify_shared("abc", _problem(dbar=0.5)).bound == 1.0
    assert len(list(counted.iterdir())) == 2


def test_the_key_is_the_problems_numbers_code_and_method(monkeypatch: pytest.MonkeyPatch) -> None:
    from workbench.results import store

    base = shared.persistent_key(_problem())
    assert base is not None and base == shared.persistent_key(_problem())
    assert shared.persistent_key(_problem(dbar=1.0 + 2.0**-52)) != base  # every bit of a number
    assert shared.persistent_key(_problem(controller="mrac")) != base
    other = _problem()
    other.theta_star = np.array([1.0, 2.0])
    assert shared.persistent_key(other) != base
    other.theta_star = np.array([1.0, 2.0 + 1e-15])
    assert shared.persistent_key(other) not in (base, shared.persistent_key(_problem()))
    odd = _problem()
    odd.loop = object()  # not numbers: no key rather than one that misses a number
    assert shared.persistent_key(odd) is None
    monkeypatch.setattr(store, "code_version", lambda: "another-code")
    assert shared.persistent_key(_problem()) != base


def test_a_real_problem_has_a_stable_key_that_skips_the_compiled_functions() -> None:
    from dataclasses import replace

    from workbench.study.model import load_study
    from workbench.worstcase.problem import build_problem

    study = load_study()
    problem = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    key = shared.persistent_key(problem)
    assert key is not None
    again = build_problem(study, controller="mrac_smc", objective="peak", jit=False)
    assert shared.persistent_key(again) == key  # new CasADi objects, other build time
    assert shared.persistent_key(problem.with_dbar(0.5)) != key
    x0 = problem.loop.x0.copy()
    x0[0] += 1e-12
    assert shared.persistent_key(replace(problem, loop=replace(problem.loop, x0=x0))) != key


@pytest.mark.parametrize("damage", ["truncated", "random bytes", "another key", "empty"])
def test_a_damaged_cached_entry_is_recomputed_with_one_warning(
    counted: Path, cache: Path, damage: str
) -> None:
    import warnings

    first = shared.certify_shared("abc", _problem())
    shared.certify_shared("abc", _problem(dbar=0.5))
    assert len(list(counted.iterdir())) == 2
    entry = cache / f"{shared.persistent_key(_problem())}{shared.SUFFIX}"
    other = cache / f"{shared.persistent_key(_problem(dbar=0.5))}{shared.SUFFIX}"
    data = entry.read_bytes()
    if damage == "truncated":
        entry.write_bytes(data[:-1])
    elif damage == "random bytes":
        entry.write_bytes(os.urandom(len(data)))
    elif damage == "another key":  # a valid entry, but written for dbar 0.5
        entry.write_bytes(other.read_bytes())
    else:
        entry.write_bytes(b"")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = shared.certify_shared("abc", _problem())
    ours = _ours(caught)
    assert len(ours) == 1 and "damaged; recomputing" in ours[0]
    assert len(list(counted.iterdir())) == 3 and again.bound == first.bound == 2.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # rewritten: read back silently, no computation
        assert shared.certify_shared("abc", _problem()).bound == 2.0
    assert len(list(counted.iterdir())) == 3 and entry.read_bytes() == data


def _unwritable(monkeypatch: pytest.MonkeyPatch, code: int) -> None:
    """Every temporary file in the cache fails with *code* (read-only folder, full disk)."""
    import errno
    import tempfile

    real = tempfile.mkstemp

    def mkstemp(*args: Any, **kwargs: Any) -> tuple[int, str]:
        if shared.CACHE_SUBDIR in str(kwargs.get("dir", "")):
            if code == errno.ENOSPC:  # the file is made, the write fails
                fd, name = real(*args, **kwargs)
                os.close(fd)
                Path(name).unlink()
            raise OSError(code, os.strerror(code))
        return real(*args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)


@pytest.mark.parametrize("fault", ["read-only", "full disk", "a file in the way"])
def test_an_unwritable_cache_runs_without_it_and_warns_once(
    counted: Path, cache: Path, monkeypatch: pytest.MonkeyPatch, fault: str
) -> None:
    import errno
    import warnings

    if fault == "read-only":
        _unwritable(monkeypatch, errno.EROFS)
    elif fault == "full disk":
        _unwritable(monkeypatch, errno.ENOSPC)
    else:  # WORKBENCH_CACHE names a file: the folder cannot even be made
        cache.parent.parent.mkdir(parents=True, exist_ok=True)
        cache.parent.write_text("not a folder")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = [shared.certify_shared("abc", _problem(dbar=d)).bound for d in (1.0, 1.0, 0.5)]
    assert got == [2.0, 2.0, 1.0]
    assert len(list(counted.iterdir())) == 3  # nothing cached, nothing crashed
    ours = _ours(caught)
    assert len(ours) == 1 and "cannot be written" in ours[0] and "running without it" in ours[0]
    if fault != "a file in the way":
        assert not any(cache.iterdir())  # no partial entry left behind


def test_the_cache_is_capped_least_recently_used_first(
    counted: Path, cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shared.certify_shared("abc", _problem(dbar=1.0))
    (entry,) = cache.glob(f"*{shared.SUFFIX}")
    size = entry.stat().st_size
    monkeypatch.setenv("WORKBENCH_CACHE_MAX_MB", str(2.5 * size / 1e6))  # room for two entries
    name = {d: f"{shared.persistent_key(_problem(dbar=d))}{shared.SUFFIX}" for d in (1.0, 2.0, 3.0)}
    os.utime(entry, (1e9, 1e9))
    shared.certify_shared("abc", _problem(dbar=2.0))
    os.utime(cache / name[2.0], (1e9 + 10, 1e9 + 10))
    shared.certify_shared("abc", _problem(dbar=1.0))  # a hit: now the most recently used
    assert len(list(counted.iterdir())) == 2
    shared.certify_shared("abc", _problem(dbar=3.0))  # over the cap: dbar 2 goes, not dbar 1
    assert sorted(p.name for p in cache.glob(f"*{shared.SUFFIX}")) == sorted([name[1.0], name[3.0]])
    shared.certify_shared("abc", _problem(dbar=1.0))
    assert len(list(counted.iterdir())) == 3
    assert shared.prune(cache, 0) and not any(cache.glob(f"*{shared.SUFFIX}"))
