"""Whether a step of ``workbench run`` is computed, reused or unavailable, decided in the parent.

:func:`triage` checks a step's saved result against its cache key (the study's hash, the code
version, the step's arguments and target) and the digest written with it; a corrupt saved
result is reported with a :class:`~workbench.errors.WorkbenchWarning` and recomputed. A step
whose last target is still its first installed candidate (:func:`known_target`) is checked
without importing anything, so that a run with every step cached imports none of the
computing modules.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from workbench.pipeline.step import Step, resolve
from workbench.results import store
from workbench.results.record import Result
from workbench.results.store import ReportPaths

__all__ = ["known_target", "triage"]


def _outputs_present(step: Step, files: list[Any]) -> bool:
    if step.out is None:
        return True
    return step.out.is_dir() and all(Path(f).exists() for f in files if isinstance(f, str))


def _cached(step: Step, paths: ReportPaths, entry: dict[str, Any], key: str) -> bool:
    """Whether the saved result of *step* has this key and intact files (warns if corrupt)."""
    if entry.get("key") != key or entry.get("status") not in ("computed", "cached"):
        return False
    folder = paths.step(step.name)
    if not all((folder / name).is_file() for name in ("result.json", "arrays.npz")):
        return False  # never finished (a killed run mid-save) or removed: recompute, no warning
    digest = entry.get("digest")
    try:
        if digest is None:  # no digest recorded: the files must at least load
            files = store.load_verified(folder, None).data.get("files", [])
        else:  # the same bytes as the run wrote: they load, without decompressing the arrays
            actual = store.digest_folder(folder)
            if actual != digest:
                raise store.CorruptResult(
                    f"{folder}: files changed since they were saved (digest mismatch)"
                )
            files = _saved_files(folder) if step.out is not None else []
    except (store.CorruptResult, OSError) as exc:
        message = f"cached result of step {step.name} is corrupt, recomputing: {exc}"
        store.warn(message)
        return False
    return _outputs_present(step, files)


def _saved_files(folder: Path) -> list[Any]:
    """The ``files`` a saved result lists (its ``result.json`` alone is read)."""
    doc = json.loads((folder / "result.json").read_text())
    files = doc.get("data", {}).get("files", []) if isinstance(doc, dict) else []
    return files if isinstance(files, list) else []


def triage(
    step: Step, paths: ReportPaths, entry: dict[str, Any], *, force: bool
) -> tuple[dict[str, Any] | None, str]:
    """Decide in the parent: an entry for an unavailable or cached step, or None and the key.

    A step whose last entry names a target that is still its first candidate found (by
    :func:`known_target`, without importing anything) is checked against the cache first, so
    that a run with every step cached imports none of the computing modules.
    """
    known = None if force else known_target(step.targets, entry.get("target"))
    if known is not None:
        key = _key(step, known)
        if _cached(step, paths, entry, key):
            base = {"title": step.title, "group": step.group, "target": known, "args": step.args}
            return {**entry, **base, "status": "cached", "wall_s": 0.0}, key
    func, target, reason = resolve(step.targets)
    base = {"title": step.title, "group": step.group, "target": target, "args": step.args}
    if func is None:
        message = f"not available in this build: {reason}"
        return {**base, "status": "unavailable", "message": message}, ""
    key = _key(step, target)
    if not force and target != known and _cached(step, paths, entry, key):
        return {**entry, **base, "status": "cached", "wall_s": 0.0}, key
    return None, key


def _key(step: Step, target: str) -> str:
    return store.cache_key(
        step=step.name,
        target=target,
        args=step.args,
        study_hash=step.study.hash,
        code=store.code_version(),
    )


def _module_exists(name: str) -> bool:
    """Whether module *name* is installed (its spec is found; the module itself is not run)."""
    if name in sys.modules:
        return True
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):  # a parent package missing, or a broken one
        return False


def known_target(targets: tuple[str | Callable[..., Result], ...], target: Any) -> str | None:
    """*target* when it is the first of the string *targets* whose module is installed.

    What :func:`resolve` would pick, told without importing: every candidate before *target*
    has no module (one that has may have landed since, so None: resolve it), and *target*'s
    module exists. The cache key holds the code version, so a function that was found in that
    module is still there when the key matches. None for callables and unknown targets.
    """
    if not isinstance(target, str):
        return None
    for candidate in targets:
        if not isinstance(candidate, str):
            return None
        module_name = candidate.split(":")[0]
        if candidate == target:
            return target if _module_exists(module_name) else None
        if _module_exists(module_name):
            return None
    return None
