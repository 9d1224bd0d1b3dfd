"""The public API of ``import workbench as wb``: names, docstring examples, a quiet import."""

from __future__ import annotations

import doctest
import json
import subprocess
import sys

import pytest

import workbench as wb

#: Public names whose example takes minutes (the whole pipeline): checked to exist, not run here.
SLOW = {"run"}
#: A typing alias has no docstring of its own (documented by :class:`workbench.Claim`).
ALIASES = {"Verdict"}
NAMES = [n for n in wb.__all__ if n != "__version__"]


def test_the_api_has_the_pipeline_and_every_name_resolves() -> None:
    assert len(NAMES) >= 8 and len(set(NAMES)) == len(NAMES)
    assert set(NAMES) == set(wb._EXPORTS)  # __all__ lists exactly what loads lazily
    for needed in ("load_study", "with_overrides", "plant_for", "build_closed_loop"):
        assert needed in NAMES
    for needed in ("simulate_scenario", "monte_carlo", "prove", "worst_case", "export_models"):
        assert needed in NAMES
    assert "run" in NAMES and set(dir(wb)) >= set(NAMES)
    for name in NAMES:
        assert getattr(wb, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = wb.nope


@pytest.mark.parametrize("name", [n for n in NAMES if n not in ALIASES])
def test_every_public_name_has_a_numpydoc_example(name: str) -> None:
    doc = getattr(wb, name).__doc__ or ""
    assert "Examples\n    --------" in doc and ">>> " in doc, name


@pytest.mark.parametrize("name", [n for n in NAMES if n not in SLOW | ALIASES])
def test_docstring_examples_run(name: str) -> None:
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(getattr(wb, name), name, globs={})
    for test in tests:
        runner.run(test)
    outcome = runner.summarize(verbose=False)
    assert outcome.attempted > 0 and outcome.failed == 0, name


def _python(code: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_workbench_loads_no_numerical_library() -> None:
    out = _python(
        "import json, sys, workbench as wb\n"
        "heavy = ('casadi', 'cvxpy', 'matplotlib', 'numpy', 'scipy', 'pydantic')\n"
        "print(json.dumps({'loaded': [m for m in heavy if m in sys.modules],"
        " 'version': wb.__version__}))"
    )
    assert out == {"loaded": [], "version": wb.__version__}


def test_importing_every_module_keeps_the_matplotlib_backend() -> None:
    out = _python(
        "import importlib, json, pkgutil, sys\n"
        "import matplotlib\n"
        "matplotlib.use('pdf')\n"
        "import workbench\n"
        "names = [m.name for m in pkgutil.walk_packages(workbench.__path__, 'workbench.')\n"
        "         if m.name != 'workbench.__main__']  # that one runs the command line\n"
        "for name in names:\n"
        "    importlib.import_module(name)\n"
        "print(json.dumps({'backend': matplotlib.get_backend(), 'modules': len(names),"
        " 'pyplot': 'matplotlib.pyplot' in sys.modules}))"
    )
    assert out["backend"] == "pdf" and out["modules"] > 60
    assert out["pyplot"] is False  # the figures draw on matplotlib.figure.Figure directly
