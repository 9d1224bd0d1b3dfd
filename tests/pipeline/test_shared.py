"""Certificates shared by the steps of one run: computed once per key, never across runs."""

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
