"""One uninterrupted, certified ``workbench design`` of the tiny study, computed once per session.

The helpers; the fixtures (``tiny_study_file``, ``uninterrupted_design``) are in conftest.py.

Two slow tests need the very same computation (about 100 CPU-s): the re-certification of the
Pareto points (test_design.py) and the determinism check of a killed and resumed design, which
compares the resumed design with an uninterrupted one (test_journal.py). With pytest-xdist the
two files run on different workers: the first to ask computes it in the session's shared
temporary folder (``tmp_path_factory.getbasetemp().parent``) under a file lock, the other waits
on the lock and reads it, the standard pattern of pytest-xdist's documentation. Without xdist it
is computed in the session's own folder. The resumed design is always computed by its own test,
in its own processes and folder: the comparison stays between two independent computations
(the design uses no cache across processes; its study has no JIT).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Designed:
    """The uninterrupted design: its study file, the study it wrote, that study's JSON document."""

    study_file: Path
    out: Path
    doc: dict[str, Any]


def design_cmd(study_file: Path, out: Path) -> list[str]:
    """``workbench design`` of *study_file* with a box budget of 1 on 2 worker processes."""
    return [
        sys.executable, "-m", "workbench", "design", str(study_file), "--out", str(out),
        "--box-budget", "1", "--workers", "2",
    ]  # fmt: skip


def design_env() -> dict[str, str]:
    """The environment of the design processes: this checkout's package first."""
    return {**os.environ, "PYTHONPATH": str(ROOT)}
