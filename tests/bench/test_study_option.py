"""``workbench bench --study FILE``: the benchmarks that take a study run on the one given, the
others refuse it (one line, exit status 2), and the document names the study."""

from __future__ import annotations

import sys
import types

import pytest

from workbench.bench import registry
from workbench.commands.cli import main
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides

#: The benchmarks whose function has a ``study`` keyword, as registered today.
TAKING = (
    "worstcase_linear",
    "falsification_peer",
    "certified_bounds",
    "certified_coverage",
    "certified_region",
    "certified_plants",
)


def test_the_benchmarks_that_take_a_study_are_those_with_a_study_keyword() -> None:
    assert tuple(name for name in registry.BENCHMARKS if registry.takes_study(name)) == TAKING
    assert not registry.takes_study("run_end_to_end")
    assert not registry.takes_study("design")


@pytest.fixture
def recording(monkeypatch: pytest.MonkeyPatch) -> list:
    """Two cheap benchmarks in a module of their own: one records the study it is given, one
    takes none."""
    seen: list = []
    module = types.ModuleType("bench_study_probe")

    def with_study(study=None):
        seen.append(study)
        return {"workbench_s": 0.0, "peer": "none", "peer_s": None, "ratio": None}

    def without_study():
        seen.append("no study")
        return {"workbench_s": 0.0, "peer": "none", "peer_s": None, "ratio": None}

    module.with_study, module.without_study = with_study, without_study
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(
        registry,
        "BENCHMARKS",
        {"takes": f"{module.__name__}:with_study", "fixed": f"{module.__name__}:without_study"},
    )
    return seen


def test_a_study_reaches_the_benchmark_and_is_named_in_the_document(recording) -> None:
    study = with_overrides(load_study(), {"worstcase.dbar": 2.0})
    result = registry.run_benchmarks(only=["takes"], study=study)
    assert recording == [study]
    assert result.data["study"] == {"name": study.name, "hash": study.hash}
    # without --study the benchmark runs on its own default and the document names none
    plain = registry.run_benchmarks(only=["takes"])
    assert recording[-1] is None and "study" not in plain.data


def test_with_a_study_and_no_only_every_benchmark_that_takes_one_runs(recording) -> None:
    registry.run_benchmarks(study=load_study())
    assert len(recording) == 1 and recording[0] is not None  # "fixed" did not run


def test_a_benchmark_that_takes_no_study_refuses_one_before_anything_runs(
    recording, capsys
) -> None:
    paper = str(DEFAULT_STUDY)
    assert main(["bench", "--only", "takes", "--only", "fixed", "--study", paper]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "--study is taken by the benchmarks takes; fixed run on the paper study only" in err
    assert recording == []  # refused before the first benchmark ran


def test_a_missing_study_file_is_one_line_and_exit_2(recording, capsys) -> None:
    assert main(["bench", "--only", "takes", "--study", "no/such/study.toml"]) == 2
    err = capsys.readouterr().err
    assert "study must be an existing TOML file" in err and err.count("\n") == 1
    assert recording == []
