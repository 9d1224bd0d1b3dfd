"""``workbench run``: order, cache, corrupt results, missing parts, interruption, bad input.

The steps here are small fakes counting their calls (the real steps are tested by their own
modules); one test runs the real modal analysis and a 2-second scenario end to end.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import tomllib
import warnings
from pathlib import Path
from typing import Any

import pytest

from workbench.commands import run as run_command
from workbench.commands.cli import main
from workbench.errors import ParameterError, WorkbenchWarning
from workbench.export.write import FORMATS
from workbench.pipeline import run as pipeline
from workbench.pipeline.run import Step, plan_steps, run
from workbench.results import store
from workbench.results.record import Result
from workbench.results.store import ReportPaths
from workbench.study.model import DEFAULT_STUDY, Study, load_study, study_from_dict

CALLS: list[str] = []


def counted(*, study: Study) -> Result:
    CALLS.append("counted")
    return Result.create("fake", {"value": 1.5}, study_name=study.name, study_hash=study.hash)


def interrupted(*, study: Study) -> Result:
    raise KeyboardInterrupt


def broken(*, study: Study) -> Result:
    raise ValueError("no convergence")


@pytest.fixture
def study() -> Study:
    return load_study()


@pytest.fixture(autouse=True)
def _reset() -> None:
    CALLS.clear()


def _steps(study: Study, *targets) -> list[Step]:
    return [Step(f"step-{i}", f"Step {i}", "modes", (t,), study) for i, t in enumerate(targets)]


def _run(study: Study, out: Path, steps: list[Step], **kw) -> Result:
    return run(study, out=out, steps=steps, no_pdf=True, quiet=True, **kw)


def test_plan_runs_every_part_in_the_documented_order(study, tmp_path) -> None:
    names = [s.name for s in plan_steps(study, ReportPaths.for_study("paper", tmp_path))]
    scenarios = [f"simulate-{n}" for n in study.scenarios]
    exports = [f"export-{f}" for f in FORMATS]
    sweeps = [f"sweep-{i + 1}" for i in range(len(study.sweeps))]
    searches = [f"worstcase-{c}" for c in pipeline.WORSTCASE_CONTROLLERS]
    expected = ["modes", "modes-calibrated", *scenarios, "prove", "worstcase"]
    # mrac_smc at the study's dbar is its search's (worstcase-mrac_smc)
    expected += ["certify-mrac", "certify-mrac_smc", "worstcase-bounds", *searches]
    redesign = ["redesign-result", "redesign-claims", "redesign-bound", "redesign-scenarios"]
    expected += [*(redesign if study.design.redesign else []), *exports, *sweeps]
    assert names == expected
    export = plan_steps(study, ReportPaths.for_study("paper", tmp_path))[names.index("export-json")]
    assert export.out == tmp_path / "paper" / "export" / "json"


def test_sweeps_listed_in_the_study_become_steps(tmp_path) -> None:
    raw = tomllib.loads(DEFAULT_STUDY.read_text())
    raw["sweeps"] = [
        {"param": "smc.eta", "values": [1.0, 2.0], "scenario": "fig2"},
        {"param": "smc.a", "values": [0.5], "scenario": "fig3"},
    ]
    steps = plan_steps(study_from_dict(raw), ReportPaths.for_study("paper", tmp_path))
    assert [s.name for s in steps[-2:]] == ["sweep-1", "sweep-2"]
    assert steps[-2].args == {"param": ["smc.eta"], "values": [[1.0, 2.0]], "scenario": "fig2"}


def test_unchanged_steps_are_reused_and_force_recomputes(study, tmp_path) -> None:
    steps = _steps(study, counted)
    first = _run(study, tmp_path, steps)
    assert first.data["steps"][0]["status"] == "computed" and CALLS == ["counted"]
    second = _run(study, tmp_path, steps)
    assert second.data["steps"][0]["status"] == "cached" and CALLS == ["counted"]
    _run(study, tmp_path, steps, force=True)
    assert CALLS == ["counted", "counted"]
    saved = Result.load(tmp_path / "paper" / "results" / "step-0")
    assert saved.data == {"value": 1.5} and saved.meta["study_hash"] == study.hash


def test_a_code_or_study_change_invalidates_the_cache(study, tmp_path, monkeypatch) -> None:
    steps = _steps(study, counted)
    _run(study, tmp_path, steps)
    monkeypatch.setattr(store, "code_version", lambda: "another-version")
    _run(study, tmp_path, steps)
    assert len(CALLS) == 2
    from workbench.study.model import with_overrides

    changed = with_overrides(study, {"smc.eta": 0.7})
    _run(changed, tmp_path, _steps(changed, counted))
    assert len(CALLS) == 3


def test_code_version_covers_the_computing_sources() -> None:
    root = store.PACKAGE_DIR.parent
    files = {p.relative_to(root).as_posix() for p in store.source_files()}
    assert "workbench/study/model.py" in files and "workbench/results/record.py" in files
    assert any(f.startswith("workbench/proofs/") for f in files)
    assert not any(f.startswith("workbench/studies/") for f in files)
    computing = [f.removeprefix("workbench/") for f in files]
    assert not any(
        f.startswith(("report/", "figures/")) or f == "pipeline/run.py" for f in computing
    )
    assert len(store.code_version()) == 16


def test_a_cached_step_is_reused_without_importing_its_module(study, tmp_path, monkeypatch) -> None:
    import sys

    from workbench.pipeline.runner import known_target

    (tmp_path / "wb_fake_step.py").write_text(
        "from workbench.results.record import Result\n"
        "def compute(*, study):\n"
        "    return Result.create('fake', {'value': 2.5}, study_name=study.name)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    steps = _steps(study, "workbench.not_landed_yet:command", "wb_fake_step:compute")
    steps = [Step("step-0", "Step 0", "modes", steps[0].targets + steps[1].targets, study)]
    first = _run(study, tmp_path / "out", steps)
    assert first.data["steps"][0]["status"] == "computed"
    assert first.data["steps"][0]["target"] == "wb_fake_step:compute"
    monkeypatch.delitem(sys.modules, "wb_fake_step")
    second = _run(study, tmp_path / "out", steps)
    assert second.data["steps"][0]["status"] == "cached"
    assert "wb_fake_step" not in sys.modules  # told from the cache alone
    # a candidate before the saved target that is installed now must be resolved (imported)
    targets = ("workbench.pipeline.sweeps:run_sweep", "wb_fake_step:compute")
    assert known_target(targets, "wb_fake_step:compute") is None
    assert known_target(targets[1:], "wb_fake_step:compute") == "wb_fake_step:compute"
    assert known_target(targets[1:], "wb_gone:compute") is None
    assert known_target(("wb_gone:compute",), "wb_gone:compute") is None
    (tmp_path / "wb_fake_step.py").unlink()  # gone from the build: resolved, unavailable
    third = _run(study, tmp_path / "out", steps)
    assert third.data["steps"][0]["status"] == "unavailable"


def test_the_parent_preloads_what_the_workers_of_a_first_run_import(
    study, tmp_path, monkeypatch
) -> None:
    import sys

    from workbench.pipeline import runner

    (tmp_path / "wb_preloaded_step.py").write_text("def compute(*, study):\n    return None\n")
    (tmp_path / "wb_preloaded_extra.py").write_text("VALUE = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("wb_preloaded_step", "wb_preloaded_extra"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.setattr(runner, "PRELOAD", ("wb_no_such_module", "wb_preloaded_extra"))
    steps = [
        Step("a", "A", "modes", ("wb_preloaded_step:compute",), study),
        Step("b", "B", "modes", ("workbench.not_landed_yet:command",), study),
    ]
    runner._preload([])  # a run of a few steps: matplotlib only
    assert "wb_preloaded_extra" not in sys.modules
    runner._preload(steps)  # a module that is not there is left to its step
    assert "wb_preloaded_step" in sys.modules and "wb_preloaded_extra" in sys.modules
    assert "wb_no_such_module" not in sys.modules
    # the real list names modules of this build only
    monkeypatch.undo()
    for name in runner.PRELOAD:
        assert importlib.util.find_spec(name) is not None, name


@pytest.mark.parametrize("damage", ["garbage-json", "truncated-npz", "edited-json"])
def test_a_corrupt_cached_result_is_recomputed_with_a_warning(study, tmp_path, damage) -> None:
    steps = _steps(study, counted)
    _run(study, tmp_path, steps)
    folder = tmp_path / "paper" / "results" / "step-0"
    if damage == "garbage-json":
        (folder / "result.json").write_text("{not json")
    elif damage == "truncated-npz":
        (folder / "arrays.npz").write_bytes((folder / "arrays.npz").read_bytes()[:10])
    else:  # still valid JSON, but not what was written
        doc = json.loads((folder / "result.json").read_text())
        doc["data"]["value"] = 99.0
        (folder / "result.json").write_text(json.dumps(doc))
    with pytest.warns(WorkbenchWarning, match="corrupt, recomputing"):
        again = _run(study, tmp_path, steps)
    assert again.data["steps"][0]["status"] == "computed" and len(CALLS) == 2
    assert Result.load(folder).data == {"value": 1.5}


def test_missing_and_failing_steps_are_reported_and_the_run_goes_on(study, tmp_path) -> None:
    steps = _steps(study, "workbench.not_landed_yet:command", broken, counted)
    result = _run(study, tmp_path, steps)
    status = [s["status"] for s in result.data["steps"]]
    assert status == ["unavailable", "failed", "computed"]
    assert "not available in this build" in result.data["steps"][0]["message"]
    assert result.data["steps"][1]["message"] == "ValueError: no convergence"
    html = (tmp_path / "paper" / "index.html").read_text()
    assert "not available in this build" in html and "no convergence" in html
    assert "step-1" in run_command.format_text(result)


def test_an_interrupted_run_leaves_the_previous_report_intact(study, tmp_path) -> None:
    _run(study, tmp_path, _steps(study, counted))
    html = tmp_path / "paper" / "index.html"
    before = html.read_bytes()
    with pytest.raises(KeyboardInterrupt):
        _run(study, tmp_path, _steps(study, counted, interrupted), force=True)
    assert html.read_bytes() == before
    manifest = json.loads((tmp_path / "paper" / "results" / "manifest.json").read_text())
    entry = manifest["steps"].get("step-0")  # what step-0's folder holds: the last run's result,
    if entry is not None:  # or this run's, reported; no entry when this run's replaced it unseen
        assert entry["status"] == "computed"
        assert entry["digest"] == store.digest_folder(tmp_path / "paper" / "results" / "step-0")
    # a worker stopped mid-save may leave a hidden temporary folder; the next run removes it;
    # a worker stopped after its save leaves a result that is recomputed, never called corrupt
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _run(study, tmp_path, _steps(study, counted))
    assert not [w for w in caught if issubclass(w.category, WorkbenchWarning)]
    assert not list((tmp_path / "paper").rglob(".*"))


SAVED_BEFORE: list[str] = []  # the digest of step-0's first result (read by forked workers)


def stamped(*, study: Study) -> Result:
    """A step whose every result differs from the last one (a new folder digest)."""
    import time

    return Result.create("fake", {"value": time.time_ns()}, study_name=study.name)


def interrupted_after_step_0_is_replaced(*, study: Study) -> Result:
    """Stop the run once step-0's worker has saved its new result (at most after 60 s)."""
    import time

    folder = store.ReportPaths.for_study(study.name, Path(SAVED_BEFORE[1])).step("step-0")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if store.digest_folder(folder) != SAVED_BEFORE[0]:
                break
        except OSError:
            pass  # between the old folder and the new one
        time.sleep(0.01)
    raise KeyboardInterrupt


def test_a_step_stopped_between_its_save_and_its_report_is_recomputed_quietly(
    study, tmp_path, monkeypatch
) -> None:
    """A run interrupted after a worker saved its step's new result but before it reported it
    (the manifest still holds the last run's entry) must not make the next run call that
    complete result corrupt: the entry is dropped, and the step is recomputed without a warning.
    """
    import os
    import time

    from workbench.report import figures

    first = _run(study, tmp_path, _steps(study, stamped))
    folder = tmp_path / "paper" / "results" / "step-0"
    SAVED_BEFORE[:] = [first.data["steps"][0]["digest"], str(tmp_path)]
    parent = os.getpid()
    real = figures.prerender

    def stuck(paths, name, result, digest):  # step-0's worker: saved, never reports
        if os.getpid() != parent and name == "step-0":
            time.sleep(120)
        return real(paths, name, result, digest)

    monkeypatch.setattr(figures, "prerender", stuck)
    steps = _steps(study, stamped, interrupted_after_step_0_is_replaced)
    with pytest.raises(KeyboardInterrupt):
        _run(study, tmp_path, steps, force=True, workers=2)
    assert store.digest_folder(folder) != SAVED_BEFORE[0]  # replaced by a complete result
    manifest = json.loads((tmp_path / "paper" / "results" / "manifest.json").read_text())
    assert "step-0" not in manifest["steps"]  # the entry that no longer describes it
    monkeypatch.setattr(figures, "prerender", real)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = _run(study, tmp_path, _steps(study, stamped))
    assert not [w for w in caught if issubclass(w.category, WorkbenchWarning)]
    assert again.data["steps"][0]["status"] == "computed"
    assert again.data["steps"][0]["digest"] == store.digest_folder(folder)


def test_report_re_renders_from_saved_results_alone(study, tmp_path, capsys) -> None:
    _run(study, tmp_path, _steps(study, counted))
    (tmp_path / "paper" / "index.html").unlink()
    assert main(["report", "--out", str(tmp_path), "--no-pdf"]) == 0
    assert (tmp_path / "paper" / "index.html").is_file() and CALLS == ["counted"]
    assert "index.html" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "no/such/study.toml"],
        ["report", "no/such/study.toml"],
        ["run", "--out", "{file}/sub"],
        ["report", "--out", "{empty}"],
    ],
    ids=["run-unknown-study", "report-unknown-study", "unwritable-out", "no-results"],
)
def test_bad_input_is_one_line_and_exit_status_2(tmp_path, capsys, argv) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    argv = [a.format(file=blocker, empty=tmp_path / "empty") for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("workbench: error: ") and "\n" not in err


def test_unwritable_output_folder_names_the_option(study, tmp_path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(ParameterError, match=r"--out must be a writable folder"):
        _run(study, tmp_path / "f", _steps(study, counted))


def test_export_is_recomputed_when_its_files_are_gone(study, tmp_path) -> None:
    def export(*, study: Study, fmt: str, out: Path) -> Result:
        CALLS.append(fmt)
        out.mkdir(parents=True, exist_ok=True)
        (out / "m.json").write_text("{}")
        return Result.create("export", {"files": [str(out / "m.json")]})

    out = tmp_path / "paper" / "export" / "json"
    steps = [Step("export-json", "Export", "export", (export,), study, {"fmt": "json"}, out)]
    _run(study, tmp_path, steps)
    _run(study, tmp_path, steps)
    assert CALLS == ["json"]
    (out / "m.json").unlink()
    _run(study, tmp_path, steps)
    assert CALLS == ["json", "json"]


@pytest.mark.slow
def test_real_steps_end_to_end_on_a_short_study(tmp_path) -> None:
    raw = tomllib.loads(DEFAULT_STUDY.read_text())
    raw["study"]["name"] = "short"
    raw["scenarios"] = {"fig2": {**raw["scenarios"]["fig2"], "duration": 2.0, "control_on": 1.0}}
    raw["sweeps"] = []
    raw["scenarios"]["fig2"]["excitation"] = {**raw["scenarios"]["fig2"]["excitation"], "stop": 1.0}
    short = study_from_dict(raw)
    paths = ReportPaths.for_study("short", tmp_path)
    names = ("modes", "simulate-fig2", "redesign-result")  # the last reads the committed design
    steps = [s for s in plan_steps(short, paths) if s.name in names]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run(short, out=tmp_path, steps=steps, no_pdf=True, quiet=True)
    status = {s["name"]: s["status"] for s in result.data["steps"]}
    assert status == dict.fromkeys(names, "computed"), result.data["steps"]
    html = paths.html.read_text()
    assert "1.2104" in html  # the computed fundamental, Tables I-II as printed
    # the box bound says at which factor c its sub-boxes were certified, and why that one
    assert "at the loop-transformation factor c = 0.96, the lowest largest floor" in html
    assert html.count("<img ") == 3  # mode shapes, the scenario and the Pareto front (its modules)


def test_an_unchanged_run_keeps_the_report_and_a_change_re_renders_it(study, tmp_path) -> None:
    first = _run(study, tmp_path, _steps(study, counted))
    html = tmp_path / "paper" / "index.html"
    stamp = html.stat().st_mtime_ns
    again = _run(study, tmp_path, _steps(study, counted))
    assert again.data["report_s"] == 0.0 and html.stat().st_mtime_ns == stamp
    _run(study, tmp_path, _steps(study, counted, broken))
    assert html.stat().st_mtime_ns != stamp and "no convergence" in html.read_text()
    assert first.data["steps"][0]["status"] == "computed"


def test_steps_run_side_by_side_give_the_same_manifest(study, tmp_path) -> None:
    one = _run(study, tmp_path / "one", _steps(study, counted, broken, counted), workers=1)
    two = _run(study, tmp_path / "two", _steps(study, counted, broken, counted), workers=2)
    strip = [{k: s[k] for k in ("name", "status", "title")} for s in one.data["steps"]]
    assert strip == [{k: s[k] for k in ("name", "status", "title")} for s in two.data["steps"]]


FAKE_RUN = """
import json, os, sys, time
from pathlib import Path
out, cache = Path(sys.argv[-1]), Path(os.environ["WORKBENCH_CACHE"])
first = not cache.exists()  # the cold run starts from no cache at all
cache.mkdir(parents=True, exist_ok=True)
out.mkdir(parents=True, exist_ok=True)
time.sleep(0.3 if first else 0.05)
status = "computed" if first else "cached"
steps = [{"name": "modes", "status": status}, {"name": "prove", "status": status}]
print(json.dumps({"steps": steps, "report_s": 0.1 if first else 0.0, "provenance": {}}))
"""


def test_bench_times_a_cold_and_a_cached_run_in_new_processes(tmp_path, monkeypatch) -> None:
    import sys

    from workbench.bench import run as bench

    script = tmp_path / "fake_run.py"
    script.write_text(FAKE_RUN)
    monkeypatch.setattr(bench, "COMMAND", (sys.executable, str(script), "--out"))
    out = bench.bench_run_end_to_end()
    assert set(out) >= {"workbench_s", "peer", "peer_s", "ratio", "cached_s", "cached_ratio"}
    assert out["steps"] == {"modes": "computed", "prove": "computed"}
    assert out["cached"]["steps"] == {"modes": "cached", "prove": "cached"} and out["all_cached"]
    # new processes: the cold one slept 0.3 s, the cached one 0.05 s, plus interpreter start
    # (which of the two took longer is not asserted: a start on a loaded machine can outlast
    # the 0.25 s between the sleeps)
    assert out["cold_s"] >= 0.3 and out["cached_s"] >= 0.05
    assert out["peer_s"] == 30.0 and out["ratio"] == pytest.approx(30.0 / out["cold_s"])
    assert out["cached_ratio"] == pytest.approx(1.0 / out["cached_s"])
    assert out["cold"]["cpu_s"] > 0 and out["cold"]["report_s"] == 0.1
    # the fake prints the document `workbench run --json` prints: data and provenance at the top
    real = _run(load_study(), tmp_path / "real", _steps(load_study(), counted)).document()
    assert {"steps", "report_s", "provenance"} <= set(real) and real["steps"][0]["status"]
    assert real["steps"][0]["cpu_s"] >= 0 and real["report_cpu_s"] >= 0


def test_the_idle_estimate_schedules_cpu_seconds_as_the_run_does() -> None:
    from workbench.bench import run as bench

    cpu = {
        "certify-mrac": 10.0,
        "certify-mrac_smc": 10.0,
        "worstcase-bounds": 5.0,  # starts after both certificates: at 10 s, on either core
        "simulate-fig2": 3.0,  # waits for no one, but the certificates have the longer chains
    }
    assert bench.idle_estimate_s(cpu, 2.0) == pytest.approx(10.0 + 5.0 + 2.0)
    assert bench.idle_estimate_s(cpu, 2.0, workers=1) == pytest.approx(28.0 + 2.0)


def test_bench_names_a_run_that_fails(tmp_path, monkeypatch) -> None:
    import sys

    from workbench.bench import run as bench

    script = tmp_path / "fail.py"
    script.write_text("import sys\nsys.exit('study.toml: no such file')\n")
    monkeypatch.setattr(bench, "COMMAND", (sys.executable, str(script), "--out"))
    with pytest.raises(RuntimeError, match="status 1: study.toml: no such file"):
        bench.bench_run_end_to_end()


def test_a_calibrated_study_also_runs_the_modes_as_given(study, tmp_path) -> None:
    from workbench.study.model import with_overrides

    calibrated = with_overrides(study, {"calibration.mode": "calibrated"})
    steps = plan_steps(calibrated, ReportPaths.for_study("paper", tmp_path))
    assert [s.name for s in steps[:2]] == ["modes", "modes-as-given"]
    assert steps[1].study.calibration.mode == "as_given"


def test_a_second_run_into_the_same_folder_is_refused(study, tmp_path) -> None:
    paths = ReportPaths.for_study("paper", tmp_path)
    with store.exclusive(paths):
        with pytest.raises(ParameterError, match="another `workbench run` is writing there"):
            _run(study, tmp_path, _steps(study, counted))
    assert _run(study, tmp_path, _steps(study, counted)).data["steps"][0]["status"] == "computed"


def test_an_unreadable_manifest_is_reported_and_everything_recomputed(study, tmp_path) -> None:
    steps = _steps(study, counted)
    _run(study, tmp_path, steps)
    (tmp_path / "paper" / "results" / "manifest.json").write_text("[1, 2")
    with pytest.warns(WorkbenchWarning, match="unreadable"):
        again = _run(study, tmp_path, steps)
    assert again.data["steps"][0]["status"] == "computed" and len(CALLS) == 2


def test_report_shows_a_corrupt_saved_result_as_such(study, tmp_path) -> None:
    from workbench.report.render import render_report

    _run(study, tmp_path, _steps(study, counted))
    (tmp_path / "paper" / "results" / "step-0" / "result.json").write_text("{}")
    with pytest.warns(WorkbenchWarning, match="step-0 is corrupt"):
        render_report(ReportPaths.for_study("paper", tmp_path), no_pdf=True)
    assert "the saved result could not be read" in (tmp_path / "paper" / "index.html").read_text()


def partial(*, study: Study) -> Result:
    return Result.create("worstcase", {"found": 0.1, "interrupted": True})


def test_a_step_that_was_interrupted_stops_the_run_and_is_not_saved(study, tmp_path) -> None:
    with pytest.raises(KeyboardInterrupt):
        _run(study, tmp_path, _steps(study, partial), workers=1)
    assert not (tmp_path / "paper" / "results" / "step-0").exists()


def test_a_first_run_starts_the_typically_longest_steps_first(study, tmp_path) -> None:
    from workbench.pipeline import runner

    steps = [
        Step("short", "Short", "export", (counted,), study),
        Step("long", "Long", "export", (counted,), study, typical_s=100.0),
        Step("sim", "Sim", "simulate", (counted,), study),
    ]
    started: list[str] = []
    runner.execute(
        steps,
        ReportPaths(tmp_path / "r"),
        {},
        force=False,
        workers=2,
        done=lambda step, entry: None,
        starting=lambda step: started.append(step.name),
    )
    assert started == ["long", "sim", "short"]
    # in the real plan the adaptive certificates come first, the bounds reading them after
    plan = plan_steps(study, ReportPaths(tmp_path / "p"))
    rank = runner.priorities(plan, {})
    ranked = sorted(plan, key=lambda s: -rank[s.name])
    first = [s.name for s in ranked[:3]]
    assert first == ["certify-mrac", "certify-mrac_smc", "worstcase-mrac_smc"]
    bounds = next(s for s in plan if s.name == "worstcase-bounds")
    assert set(first) <= set(bounds.after)
    mrac = next(s for s in plan if s.name == "certify-mrac")
    assert mrac.args == {"controller": "mrac", "dbars": [1.0, 2.0]}


def sleeping(*, study: Study) -> Result:
    import time

    time.sleep(60)  # stopped by the run long before
    return counted(study=study)


def test_an_entry_sent_but_unread_when_the_run_stops_is_still_reported(study, tmp_path) -> None:
    """Ctrl-C while a finished worker's entry waits unread in its pipe: the entry is reported
    all the same (the worker saved the result before sending it), so the next run reuses the
    step instead of computing it again."""
    import multiprocessing
    import time

    from workbench.pipeline import runner

    paths = ReportPaths(tmp_path / "r")
    steps = [
        Step("quick", "Quick", "export", (counted,), study, typical_s=100.0),
        Step("slow", "Slow", "export", (sleeping,), study, typical_s=50.0),
    ]
    entries: dict[str, dict] = {}

    def starting(step: Step) -> None:
        if step.name != "slow":
            return
        deadline = time.monotonic() + 60  # until quick's worker has sent its entry and exited
        while len(multiprocessing.active_children()) > 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        raise KeyboardInterrupt  # the parent stops before reading it

    with pytest.raises(KeyboardInterrupt):
        runner.execute(
            steps, paths, {}, force=False, workers=2,
            done=lambda step, entry: entries.__setitem__(step.name, entry), starting=starting,
        )  # fmt: skip
    assert list(entries) == ["quick"] and entries["quick"]["status"] == "computed"
    assert not multiprocessing.active_children()  # the slow worker was stopped
    again: dict[str, dict] = {}
    runner.execute(
        steps[:1], paths, entries, force=False, workers=2,
        done=lambda step, entry: again.__setitem__(step.name, entry), starting=lambda step: None,
    )  # fmt: skip
    assert again["quick"]["status"] == "cached"


def _events(
    steps: list[Step], tmp_path: Path, workers: int, label: Any, *, idle: bool = False
) -> list[str]:
    """What ``runner.execute`` of fresh *steps* reports, in order: ``label("start", step)``,
    ``label("done", step)`` and, with *idle*, ``"idle"`` for its idle work."""
    from workbench.pipeline import runner

    events: list[str] = []
    runner.execute(
        steps,
        ReportPaths(tmp_path / "r"),
        {},
        force=False,
        workers=workers,
        done=lambda step, entry: events.append(label("done", step)),
        starting=lambda step: events.append(label("start", step)),
        idle=(lambda: events.append("idle")) if idle else None,
    )
    return events


@pytest.mark.parametrize("workers", [1, 2])
def test_a_step_starts_after_the_steps_it_reads(study, tmp_path, workers) -> None:
    from workbench.pipeline import runner

    steps = [
        Step("reader", "Reader", "export", (counted,), study, typical_s=50.0, after=("writer",)),
        Step("other", "Other", "export", (counted,), study, typical_s=20.0),
        Step("writer", "Writer", "export", (counted,), study, typical_s=10.0),
    ]
    events = _events(steps, tmp_path, workers, lambda what, step: f"{what} {step.name}")
    assert events.index("done writer") < events.index("start reader")
    assert sorted(e for e in events if e.startswith("done")) == [
        "done other",
        "done reader",
        "done writer",
    ]
    # the writer carries the reader's seconds: it starts first when steps run side by side
    assert runner.priorities(steps, {}) == {"reader": 50.0, "other": 20.0, "writer": 60.0}
    if workers > 1:
        assert events[0] == "start writer"


@pytest.mark.parametrize(("workers", "calls"), [(2, 1), (1, 0)])
def test_the_idle_work_runs_once_after_the_last_step_has_started(
    study, tmp_path, workers, calls
) -> None:
    """The parent's idle work (the report's imports) comes once, when every step has started
    and a worker is free, so no fork follows it; a run in one process has no idle core."""
    steps = [Step(f"s{i}", f"S{i}", "export", (counted,), study) for i in range(3)]
    events = _events(steps, tmp_path, workers, lambda what, step: what, idle=True)
    assert events.count("idle") == calls and events.count("done") == 3
    if calls:
        last_start = max(i for i, e in enumerate(events) if e == "start")
        assert events.index("idle") > last_start and "done" in events[: events.index("idle")]


def test_preparing_the_report_leaves_its_pdf_as_it_was() -> None:
    """:func:`workbench.report.render.prepare` only loads: the same page gives the same PDF
    bytes before and after it."""
    from workbench.report import pdf, render

    page = "<html><body><h1>Report</h1><p>tip 0.0123 mm</p></body></html>"
    before = pdf.html_to_pdf(page).payload
    render.prepare(pdf=True)
    assert pdf.html_to_pdf(page).payload == before


def test_steps_waiting_for_each_other_still_run(study, tmp_path) -> None:
    from workbench.pipeline import runner

    steps = [
        Step("a", "A", "export", (counted,), study, after=("b",)),
        Step("b", "B", "export", (counted,), study, after=("a",)),
    ]
    done: list[str] = []
    for workers in (1, 2):
        runner.execute(
            steps,
            ReportPaths(tmp_path / f"r{workers}"),
            {},
            force=False,
            workers=workers,
            done=lambda step, entry: done.append(entry["status"]),
            starting=lambda step: None,
        )
    assert done == ["computed"] * 4


def test_bench_runs_with_the_bytecode_cache_a_user_has(tmp_path, monkeypatch) -> None:
    from workbench.bench import run as bench

    seen: dict[str, str] = {}

    def fake_run(command, *, env, **kwargs):  # noqa: ANN001, ANN003
        seen.update(env)
        return subprocess.CompletedProcess(command, 1, stdout="", stderr="stopped here")

    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    monkeypatch.setattr(bench.subprocess, "run", fake_run)
    with pytest.raises(RuntimeError, match="status 1: stopped here"):
        bench.timed_run(tmp_path / "out", tmp_path / "cache")
    assert "PYTHONDONTWRITEBYTECODE" not in seen
    assert seen["WORKBENCH_CACHE"] == str(tmp_path / "cache")
