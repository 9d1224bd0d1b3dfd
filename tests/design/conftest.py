"""The design tests' session fixtures: the tiny study's file and its uninterrupted design
(computed once per session, shared across pytest-xdist workers; see shared_design.py)."""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from workbench.design.studyfile import dump_toml
from workbench.study.model import study_from_dict

from ..session_shared import locked, shared_folder
from .shared_design import Designed, design_cmd, design_env
from .test_design import tiny_raw


@pytest.fixture(scope="session")
def _shared_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder every worker of this session sees (the session's own one without xdist)."""
    return shared_folder(tmp_path_factory, "tiny-design")


@pytest.fixture(scope="session")
def tiny_study_file(_shared_folder: Path) -> Path:
    """The tiny study (test_design.tiny_raw) as a study file, one for the whole session."""
    path = _shared_folder / "tiny.toml"
    with locked(_shared_folder / ".lock"):
        if not path.exists():
            tmp = path.with_suffix(".tmp")
            tmp.write_text(dump_toml(study_from_dict(tiny_raw()), {}))
            tmp.replace(path)
    return path


@pytest.fixture(scope="session")
def uninterrupted_design(_shared_folder: Path, tiny_study_file: Path) -> Callable[[], Designed]:
    """A function giving the uninterrupted design, computing it on the session's first call.

    A function rather than the value, so that a test can compute its own work first and ask for
    this one after (the other worker computes it meanwhile). A failed design fails every test
    that asks for it, with the design's stderr, and is not computed again.
    """
    out = _shared_folder / "fresh" / "tiny-redesign.toml"
    failed = _shared_folder / "failed.txt"

    def get() -> Designed:
        with locked(_shared_folder / ".design.lock"):
            if not out.with_suffix(".json").exists() and not failed.exists():
                out.parent.mkdir(exist_ok=True)
                run = subprocess.run(
                    design_cmd(tiny_study_file, out),
                    env=design_env(),
                    capture_output=True,
                    text=True,
                    timeout=1200,
                )
                if run.returncode != 0:
                    failed.write_text(f"exit {run.returncode}: {run.stderr[-2000:]}")
        if failed.exists():
            pytest.fail(f"the uninterrupted design failed: {failed.read_text()}")
        return Designed(tiny_study_file, out, json.loads(out.with_suffix(".json").read_text()))

    return get
