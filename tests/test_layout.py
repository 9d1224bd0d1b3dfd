"""The faces of the packages: every package names its public API, and importing one is cheap."""

from __future__ import annotations

import ast
import importlib
import json
import pkgutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

import workbench

ROOT = Path(workbench.__file__).resolve().parent
PACKAGES = ["workbench"] + sorted(
    m.name for m in pkgutil.walk_packages(workbench.__path__, "workbench.") if m.ispkg
)
#: Libraries that importing a package (not reading one of its names) must not load.
HEAVY = ("casadi", "cvxpy", "flint", "matplotlib", "numpy", "scipy", "pydantic")


def _init_of(package: str) -> Path:
    return ROOT.parent.joinpath(*package.split("."), "__init__.py")


def _python(code: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_every_package_is_found() -> None:
    on_disk = sorted(
        ".".join(p.parent.relative_to(ROOT.parent).parts) for p in ROOT.rglob("__init__.py")
    )
    assert PACKAGES == sorted(on_disk) and len(PACKAGES) >= 25


@pytest.mark.parametrize("package", PACKAGES)
def test_every_package_has_a_docstring_and_a_literal_all(package: str) -> None:
    tree = ast.parse(_init_of(package).read_text(encoding="utf-8"))
    doc = ast.get_docstring(tree) or ""
    assert len(doc.split()) >= 12, package  # says which concept lives there
    literal = [
        node.value
        for node in tree.body
        if isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets)
    ]
    assert len(literal) == 1 and isinstance(literal[0], ast.List), package
    names = [ast.literal_eval(e) for e in literal[0].elts]
    assert names and len(set(names)) == len(names), package


@pytest.mark.parametrize("package", PACKAGES)
def test_every_name_in_all_resolves(package: str) -> None:
    module = importlib.import_module(package)
    submodules = {m.name for m in pkgutil.iter_modules(module.__path__)}
    assert set(dir(module)) >= set(module.__all__)
    for name in module.__all__:
        value = getattr(module, name)
        if isinstance(value, types.ModuleType):  # a package whose modules are its API (proofs)
            assert value.__name__ == f"{package}.{name}", (package, name)
        else:  # a name that shadows a sub-module would resolve differently after its import
            assert name not in submodules, (package, name)
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        _ = module.not_a_name


def _typing_imports(package: str) -> dict[str, str]:
    """Name -> module of the ``if TYPE_CHECKING:`` imports of a package's ``__init__``."""
    tree = ast.parse(_init_of(package).read_text(encoding="utf-8"))
    out: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.module, package
                out |= {alias.name: imp.module for alias in imp.names}
    return out


@pytest.mark.parametrize("package", PACKAGES)
def test_type_checkers_see_the_names_that_load_at_run_time(package: str) -> None:
    """The ``TYPE_CHECKING`` imports (what mypy and editors read) match ``__all__`` and the
    objects the lazy ``__getattr__`` returns."""
    module = importlib.import_module(package)
    typed = _typing_imports(package)
    names = [n for n in module.__all__ if not isinstance(getattr(module, n), types.ModuleType)]
    assert set(typed) == set(names) - {"__version__"}, package
    for name, source in typed.items():
        assert getattr(module, name) is getattr(importlib.import_module(source), name)


def test_importing_every_package_loads_no_numerical_library() -> None:
    out = _python(
        "import importlib, json, sys\n"
        f"for name in {PACKAGES!r}:\n"
        "    importlib.import_module(name)\n"
        f"print(json.dumps({{'loaded': [m for m in {HEAVY!r} if m in sys.modules]}}))"
    )
    assert out == {"loaded": []}


def test_reading_every_public_name_never_imports_pyplot() -> None:
    out = _python(
        "import importlib, json, sys\n"
        "import matplotlib\n"
        "matplotlib.use('pdf')\n"
        "count = 0\n"
        f"for name in {PACKAGES!r}:\n"
        "    module = importlib.import_module(name)\n"
        "    for public in module.__all__:\n"
        "        getattr(module, public)\n"
        "        count += 1\n"
        "print(json.dumps({'names': count, 'backend': matplotlib.get_backend(),"
        " 'pyplot': 'matplotlib.pyplot' in sys.modules}))"
    )
    assert out["names"] >= 200 and out["backend"] == "pdf"
    assert out["pyplot"] is False
