"""Where a study's saved results live, and how the run cache decides they are still valid.

Layout under the reports folder (``reports/`` by default)::

    reports/<study>/index.html            the report (written last, atomically)
    reports/<study>/report.pdf            the same report as PDF
    reports/<study>/results/manifest.json one entry per step: status, cache key, digest
    reports/<study>/results/<step>/       result.json + arrays.npz (see workbench.results.record)
    reports/<study>/export/<format>/      the symbolic export
    reports/<study>/figures/              rendered figures, keyed by result digest

A cached step is reused only when its cache key (study hash, code version, step arguments)
matches and the saved files still have the digest recorded when they were written; anything
else is recomputed, with a warning when the saved files were unreadable or altered.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from workbench.errors import ParameterError, WorkbenchWarning
from workbench.results.outputs import atomic_write_text, check_output, only, remove_temporaries
from workbench.results.record import SAVED_FILES, Result, read_saved, to_jsonable, versions

MANIFEST_SCHEMA = 1
PACKAGE_DIR = Path(__file__).resolve().parent.parent

#: Parts of the package that never change a step's numbers: the report itself, the pipeline
#: driving the steps, and the figures (re-rendered from saved results with their own key); the
#: study files count through the study's own hash.
_NOT_COMPUTATION = (
    "report/",
    "figures/",
    "commands/",
    "bench/",
    "pipeline/run.py",
    "pipeline/runner.py",
    "results/store.py",
    "__main__.py",
    "studies/",
)


@dataclass(frozen=True)
class ReportPaths:
    """Folders and files of one study's report under a reports root."""

    root: Path

    @classmethod
    def for_study(cls, name: str, out: str | Path | None = None) -> ReportPaths:
        """Paths for study *name* under *out* (default ``reports`` in the working folder)."""
        return cls(Path(out if out is not None else "reports") / name)

    @property
    def results(self) -> Path:
        """Saved step results and the manifest."""
        return self.root / "results"

    @property
    def manifest(self) -> Path:
        """The run manifest (one entry per step)."""
        return self.results / "manifest.json"

    @property
    def export(self) -> Path:
        """Destination of the symbolic export."""
        return self.root / "export"

    @property
    def figures(self) -> Path:
        """Figure cache, keyed by result digest and figure code."""
        return self.root / "figures"

    @property
    def html(self) -> Path:
        """The HTML report."""
        return self.root / "index.html"

    @property
    def pdf(self) -> Path:
        """The PDF report."""
        return self.root / "report.pdf"

    def step(self, name: str) -> Path:
        """The folder holding step *name*'s saved result."""
        return self.results / name


@contextlib.contextmanager
def exclusive(paths: ReportPaths) -> Iterator[None]:
    """Hold ``results/run.lock`` while a run writes, so two runs never mix their files.

    Raises
    ------
    ParameterError
        Another run holds the lock.
    """
    paths.results.mkdir(parents=True, exist_ok=True)
    with open(paths.results / "run.lock", "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise ParameterError(
                f"--out must not be in use by another run, got {str(paths.root)!r} (another "
                "`workbench run` is writing there; wait for it or choose another --out)"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def remove_leftovers(paths: ReportPaths) -> None:
    """Delete the temporaries a killed run left behind (the workbench's names only)."""
    for folder in (paths.root, paths.results, paths.figures, paths.export):
        remove_temporaries(folder)


#: What a report folder holds besides ``results/`` (see :class:`ReportPaths`).
REPORT_ENTRIES = ("index.html", "report.pdf", "export", "figures")


def ensure_writable(folder: Path, option: str = "--out", *, create: bool = True) -> None:
    """Check that *folder* can receive a report, create it, else a one-line ParameterError.

    *folder* must be new, empty or an earlier report (``results/`` and the files of
    :data:`REPORT_ENTRIES`, nothing else), so a user's own files are never overwritten.

    Parameters
    ----------
    folder
        The folder that will receive the report (``<reports>/<study>``).
    option
        The command-line option to name in the error message.
    create
        Create *folder* (and its parents); False only checks, for a caller that may still
        refuse before writing anything.
    """
    check_output(folder, option=option, foreign=only(REPORT_ENTRIES, "results"))
    for sub in ("results", "figures", "export"):
        if (folder / sub).exists() and not (folder / sub).is_dir():
            raise ParameterError(
                f"{option} must hold a report's folders, got {str(folder)!r} "
                f"({str(folder / sub)!r} is a file, not a folder)"
            )
    if not create:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ParameterError(
            f"{option} must be a writable folder, got {str(folder)!r} ({reason})"
        ) from None


def source_files() -> list[Path]:
    """The package's computing sources (``.py`` and ``.toml``) that :func:`code_version` hashes."""
    files = []
    for path in sorted(PACKAGE_DIR.rglob("*")):
        rel = path.relative_to(PACKAGE_DIR)
        if rel.as_posix().startswith(_NOT_COMPUTATION):
            continue
        if path.suffix in (".py", ".toml") and "__pycache__" not in rel.parts:
            files.append(path)
    return files


@lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of every source file that can change a step's numbers, plus dependency versions.

    An uncommitted edit changes it too, so the cache never reuses results of older code.

    Returns
    -------
    str
        The first 16 hex digits of a SHA-256.
    """
    digest = hashlib.sha256()
    digest.update(json.dumps(versions(), sort_keys=True).encode())
    for path in source_files():
        digest.update(str(path.relative_to(PACKAGE_DIR.parent)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def cache_key(*, step: str, target: str, args: dict[str, Any], study_hash: str, code: str) -> str:
    """The cache key of one step: what it runs, with which arguments, on which study and code."""
    text = json.dumps(
        {
            "step": step,
            "target": target,
            "args": to_jsonable(args),
            "study": study_hash,
            "code": code,
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def digest_folder(folder: Path) -> str:
    """SHA-256 of a saved result's ``result.json`` and ``arrays.npz`` (raises OSError if absent)."""
    return _digest(read_saved(folder))


def _digest(payloads: dict[str, bytes]) -> str:
    digest = hashlib.sha256()
    for name in SAVED_FILES:
        digest.update(name.encode())
        digest.update(payloads[name])
    return digest.hexdigest()[:16]


def warn(message: str) -> None:
    """Issue a :class:`~workbench.errors.WorkbenchWarning`, shown as one line on stderr.

    (``workbench:0: WorkbenchWarning: <message>``: the warning is about the user's files, so
    no source line of the workbench is printed with it.)
    """
    warnings.warn_explicit(message, WorkbenchWarning, filename="workbench", lineno=0)


def read_manifest(paths: ReportPaths) -> dict[str, Any]:
    """The manifest of saved steps; an empty one when absent, unreadable or of another schema.

    An unreadable manifest is reported with a :class:`~workbench.errors.WorkbenchWarning`:
    without it no saved result can be trusted, so every step is recomputed.
    """
    empty: dict[str, Any] = {"schema": MANIFEST_SCHEMA, "steps": {}}
    if not paths.manifest.exists():
        return empty
    try:
        doc = json.loads(paths.manifest.read_text())
        if not isinstance(doc, dict) or doc.get("schema") != MANIFEST_SCHEMA:
            raise ValueError(f"schema {doc.get('schema') if isinstance(doc, dict) else doc!r}")
    except (OSError, ValueError) as exc:
        message = f"{paths.manifest} is unreadable ({exc}); its results are not used"
        warn(message)
        return empty
    if not isinstance(doc.get("steps"), dict):
        doc["steps"] = {}
    return doc


def write_manifest(paths: ReportPaths, manifest: dict[str, Any]) -> None:
    """Write the manifest atomically (an interrupted write keeps the previous one)."""
    atomic_write_text(paths.manifest, json.dumps(to_jsonable(manifest), indent=2, sort_keys=True))


class CorruptResult(Exception):
    """A saved result that cannot be read, or whose files changed since they were written."""


def load_verified(folder: Path, digest: str | None) -> Result:
    """Load the result in *folder*, checking its digest when one was recorded.

    Raises
    ------
    CorruptResult
        The files are missing, unreadable, or differ from what the run wrote.
    """
    try:
        payloads = read_saved(folder)
    except OSError as exc:
        raise CorruptResult(f"{folder}: {exc.strerror or exc}") from None
    if digest is not None and _digest(payloads) != digest:
        raise CorruptResult(f"{folder}: files changed since they were saved (digest mismatch)")
    try:
        # the bytes checked are the bytes loaded (read once); bytes that match their digest are
        # what the run wrote: their arrays are read on demand
        return Result.parse(folder, payloads, lazy=digest is not None)
    except ParameterError as exc:
        raise CorruptResult(str(exc)) from None


@lru_cache(maxsize=1)
def report_code_version() -> str:
    """Hash of the report's own code, templates and figure modules (what a rendering uses)."""
    digest = hashlib.sha256()
    files = [p for d in ("report", "figures") for p in sorted((PACKAGE_DIR / d).rglob("*"))]
    files.append(PACKAGE_DIR / "study" / "text.py")  # the study file's comments, as rendered
    for path in files:
        if path.is_file() and path.suffix in (".py", ".j2", ".css"):
            digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
            digest.update(path.read_bytes())
    from importlib import metadata

    for name in ("weasyprint", "matplotlib", "jinja2"):
        try:
            digest.update(metadata.version(name).encode())
        except metadata.PackageNotFoundError:
            digest.update(b"-")
    return digest.hexdigest()[:16]
