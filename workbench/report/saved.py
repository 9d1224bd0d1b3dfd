"""The saved outcome of a run, read back from disk: the manifest and each step's result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from workbench.errors import ParameterError
from workbench.results import store
from workbench.results.record import Result
from workbench.results.store import ReportPaths


@dataclass(frozen=True)
class SavedStep:
    """One step as the report sees it.

    ``status`` is ``computed`` or ``cached`` (a result is loaded), ``unavailable`` (its module
    is not in this build), ``failed`` (it raised; ``message`` says how) or ``corrupt`` (its
    saved files could not be read back).
    """

    name: str
    title: str
    group: str
    status: str
    message: str = ""
    wall_s: float | None = None
    compute_s: float | None = None
    result: Result | None = None

    @property
    def ok(self) -> bool:
        """Whether a result was loaded."""
        return self.result is not None

    @property
    def data(self) -> dict[str, Any]:
        """The result's data (empty when there is none)."""
        return self.result.data if self.result is not None else {}


@dataclass(frozen=True)
class SavedRun:
    """The manifest of a run and its steps, in run order."""

    paths: ReportPaths
    manifest: dict[str, Any]
    steps: list[SavedStep] = field(default_factory=list)

    def group(self, name: str) -> list[SavedStep]:
        """The steps feeding report section *name*."""
        return [s for s in self.steps if s.group == name]

    def first(self, name: str) -> SavedStep | None:
        """The step called *name*, if the run had one."""
        return next((s for s in self.steps if s.name == name), None)


def load_run(paths: ReportPaths) -> SavedRun:
    """Read the manifest and every saved result under *paths*.

    Raises
    ------
    ParameterError
        No run was ever saved there.
    """
    manifest = store.read_manifest(paths)
    if not manifest.get("order"):
        raise ParameterError(
            f"study results must exist under {str(paths.results)!r}, got none "
            "(run `workbench run` first)"
        )
    steps = []
    for name in manifest["order"]:
        entry = manifest["steps"].get(name, {})
        status = entry.get("status", "not run")
        message = entry.get("message", "")
        result = None
        if status in ("computed", "cached"):
            try:
                result = store.load_verified(paths.step(name), entry.get("digest"))
            except store.CorruptResult as exc:
                status, message = "corrupt", str(exc)
                store.warn(f"saved result of step {name} is corrupt, not shown: {exc}")
        steps.append(
            SavedStep(
                name=name,
                title=entry.get("title", name),
                group=entry.get("group", name),
                status=status,
                message=message,
                wall_s=entry.get("wall_s"),
                compute_s=entry.get("compute_s"),
                result=result,
            )
        )
    return SavedRun(paths=paths, manifest=manifest, steps=steps)
