"""What the wheel carries: every data file of the package, and no top-level name but workbench."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

import workbench
from workbench.study.model import DEFAULT_STUDY

ROOT = Path(__file__).resolve().parents[1]


def test_package_data_covers_every_file_the_package_reads() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["packages"]["find"]["include"] == ["workbench", "workbench.*"]
    patterns = config["package-data"]["workbench"]
    package = ROOT / "workbench"
    data = [
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    ]
    assert "studies/paper.toml" in data and any(d.startswith("report/templates/") for d in data)
    missing = [d for d in data if not any(fnmatch.fnmatch(d, pat) for pat in patterns)]
    assert missing == [], f"not in [tool.setuptools.package-data]: {missing}"


def test_the_default_study_and_the_proofs_live_inside_the_package() -> None:
    here = Path(workbench.__file__).resolve().parent
    assert DEFAULT_STUDY == here / "studies" / "paper.toml" and DEFAULT_STUDY.is_file()
    from workbench import proofs

    assert Path(proofs.__file__).resolve().parent == here / "proofs"
    # the checkout's top-level folders are links into the package, never second copies
    for name in ("proofs", "studies"):
        top = ROOT / name
        assert top.is_symlink() and top.resolve() == (ROOT / "workbench" / name).resolve()
