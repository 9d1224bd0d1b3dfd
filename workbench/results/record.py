"""Results: JSON-able data + named arrays + provenance, saved as ``result.json`` + ``arrays.npz``.

Every command returns a :class:`Result`. Saving is atomic (a temporary folder beside the target,
then a rename), so an interrupted save never leaves a half-written result behind, and an earlier
result at the same place survives until the new one is complete. Nothing is pickled.

Every output location a command writes (``--out`` of simulate, worstcase, export, run and report)
goes through :func:`check_output` before any work and again when written: a folder is only
created, or replaced when everything in it is something the workbench writes there (a saved
result, an export, a report); a user's files are never deleted or overwritten, the command
refuses with one line instead. Write failures (a full disk, a read-only folder) become a
one-line :class:`~workbench.errors.ParameterError`, and the temporary files are removed.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import re
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import ENVIRONMENT_ERRNO, ParameterError, describe, describe_path

SCHEMA = 1
#: zlib level of ``arrays.npz``: the simulations' float traces shrink about as much at 1 as at
#: numpy's 6 (12.04 against 11.92 MB for the 28.8 MB of a scenario), in 65 % of the time.
NPZ_LEVEL = 1


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write *arrays* to *path* as :func:`numpy.savez_compressed` does, at :data:`NPZ_LEVEL`.

    The same archive (one ``<name>.npy`` per array, deflated, ZIP64), read back by
    :func:`numpy.load`; only the compression level differs.
    """
    import zipfile

    from numpy.lib import format as npy

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=NPZ_LEVEL) as archive:
        for name, value in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                npy.write_array(member, np.asanyarray(value), allow_pickle=True)


#: Files of a saved result (and its figures folder, see :meth:`Result.save`).
RESULT_FILES = ("result.json", "arrays.npz", "figures")
#: Names of the temporary files and folders the workbench writes before a rename:
#: ``.<name>.<8 random characters>`` (tempfile), ``.<name>.old.<pid>`` (a replaced folder).
TEMPORARY = re.compile(r"^\.(.+\.(old\.\d+|[A-Za-z0-9_]{8})|write-test\.[A-Za-z0-9_]{8})$")


@lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """Versions of the workbench and the numerical packages it depends on."""
    from importlib import metadata

    out: dict[str, str] = {"python": platform.python_version()}
    for name in ("beam-workbench", "casadi", "numpy", "scipy", "control", "cvxpy", "matplotlib"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit of the working tree the package was loaded from (``unknown`` outside git)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if out.returncode != 0:
        return "unknown"
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def provenance(study_name: str = "", study_hash: str = "") -> dict[str, Any]:
    return {
        "study": study_name,
        "study_hash": study_hash,
        "versions": versions(),
        "git_commit": git_commit(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()} {platform.system()} {os.cpu_count()} cores",
    }


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and paths into plain JSON types."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        value = float(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None if np.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, Path):
        return str(value)
    return value


@dataclass(frozen=True)
class Result:
    """The outcome of one command: ``kind`` (e.g. ``"simulate"``), ``data`` and ``arrays``."""

    kind: str
    data: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def create(
        cls,
        kind: str,
        data: dict[str, Any],
        *,
        study_name: str = "",
        study_hash: str = "",
        arrays: dict[str, np.ndarray] | None = None,
    ) -> Result:
        return cls(
            kind=kind,
            data=to_jsonable(data),
            arrays={k: np.asarray(v) for k, v in (arrays or {}).items()},
            meta=provenance(study_name, study_hash),
        )

    def document(self) -> dict[str, Any]:
        """The JSON document: the data plus a ``provenance`` entry."""
        return {**self.data, "provenance": self.meta}

    def _repr_html_(self) -> str:
        from workbench.notebook import html_table, result_rows

        return html_table(result_rows(self.kind, self.data))

    def save(self, folder: str | Path, *, option: str = "--out") -> Path:
        """Write ``result.json`` and ``arrays.npz`` into *folder*, atomically.

        *folder* must be new, empty or an earlier saved result (see :func:`check_output`);
        *option* names it in error messages.
        """
        target = check_output(folder, option=option)

        def write(tmp: Path) -> None:
            doc = {"schema": SCHEMA, "kind": self.kind, "meta": self.meta, "data": self.data}
            (tmp / "result.json").write_text(json.dumps(doc, indent=2, sort_keys=True))
            write_npz(tmp / "arrays.npz", self.arrays)

        return write_folder(target, write, option=option, keep=("figures",))

    @classmethod
    def load(cls, folder: str | Path) -> Result:
        """Load a saved result; a missing or corrupt one raises ParameterError."""
        folder = Path(folder)
        try:
            doc = json.loads((folder / "result.json").read_text())
            with np.load(folder / "arrays.npz", allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
            if doc.get("schema") != SCHEMA:
                raise ValueError(f"schema {doc.get('schema')!r}, expected {SCHEMA}")
            return cls(kind=doc["kind"], data=doc["data"], arrays=arrays, meta=doc["meta"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ParameterError(
                f"result folder {str(folder)!r} must hold a valid saved result, got: {exc}"
            ) from None


# ---------------------------------------------------------------- output locations


def _entries(folder: Path) -> list[str]:
    """Names in *folder* other than the workbench's own temporaries."""
    return sorted(p.name for p in folder.iterdir() if not TEMPORARY.match(p.name))


def only(names: Iterable[str], marker: str, kind: str | None = None) -> Callable[[Path], list[str]]:
    """A check: the entries of a folder that are not *names* plus *marker* (a JSON file).

    Without *marker* in the folder (or, with *kind*, with a marker of another ``kind``) every
    entry counts as foreign; an empty folder has none.
    """
    allowed = set(names) | {marker}

    def foreign(folder: Path) -> list[str]:
        entries = _entries(folder)
        if not entries:
            return []
        if marker not in entries:
            return entries
        if kind is not None:
            try:
                doc = json.loads((folder / marker).read_text())
            except (OSError, ValueError):
                doc = None
            if not (isinstance(doc, dict) and doc.get("kind") == kind):
                return entries
        return [e for e in entries if e not in allowed]

    return foreign


#: The check of a saved :class:`Result` folder (names decide, not contents: a damaged earlier
#: result may be replaced).
saved_result = only(RESULT_FILES, "result.json")


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def check_output(
    out: str | Path | None,
    *,
    option: str = "--out",
    foreign: Callable[[Path], list[str]] = saved_result,
) -> Path:
    """Validate an output folder before any work; return it as a Path.

    Parameters
    ----------
    out
        The folder to write (it need not exist).
    option
        The option or argument to name in messages.
    foreign
        The entries of an existing folder that this command did not write there; the folder
        may be replaced only when there are none.

    Raises
    ------
    ParameterError
        *out* is empty, an existing file, a folder holding other files, below a file, or not
        writable.
    """
    text = "" if out is None else str(out)
    if text.strip() == "":
        raise ParameterError(f"{option} must be a folder path, got {text!r}")
    target = Path(text)
    shown = describe_path(text)
    for name in target.parts:
        if len(name.encode()) > 255:
            raise ParameterError(
                f"{option} must have names of at most 255 bytes, got {shown} "
                f"(a name of {len(name.encode())} bytes)"
            )
    if target.is_symlink() and not target.exists():
        raise ParameterError(f"{option} must not be a dangling link, got {shown}")
    if target.exists():
        if not target.is_dir():
            raise ParameterError(f"{option} must be a folder, got {shown} (an existing file)")
        try:
            others = foreign(target)
        except OSError as exc:
            reason = _why(exc)
            raise ParameterError(
                f"{option} must be a readable folder, got {shown} ({reason})"
            ) from None
        if others:
            raise ParameterError(
                f"{option} must be a new or empty folder, or one the workbench wrote, got {shown} "
                f"(it holds {len(others)} entries the workbench did not write, e.g. "
                f"{describe(others[0])}; nothing was changed: choose another folder)"
            )
    base = _nearest_existing(target.parent if not target.exists() else target)
    if not base.is_dir():
        raise ParameterError(
            f"{option} must be a writable folder, got {shown} ({describe_path(base)} is a file)"
        )
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ParameterError(
            f"{option} must be a writable folder, got {shown} ({_why(exc)})"
        ) from None
    return target


def check_output_file(
    out: str | Path | None,
    *,
    option: str = "--out",
    ours: Callable[[Path], bool] = lambda path: False,
) -> Path:
    """Validate an output *file* before any work (e.g. ``design --out FILE.toml``).

    An existing file is replaced only when ``ours(path)`` says the workbench wrote it (by
    default never); the folder it goes into is checked as by :func:`check_output`.
    Write it with :func:`atomic_write_text` or :func:`atomic_write_bytes`.
    """
    text = "" if out is None else str(out)
    if text.strip() == "" or text.endswith(("/", os.sep)):
        raise ParameterError(f"{option} must be a file path, got {text!r}")
    target = Path(text)
    shown = describe_path(text)
    if target.is_dir():
        raise ParameterError(f"{option} must be a file, got {shown} (an existing folder)")
    if target.exists() and not ours(target):
        raise ParameterError(
            f"{option} must be a new file or one the workbench wrote, got {shown} (it exists "
            "and was not written by the workbench; nothing was changed: choose another name)"
        )
    check_output(target.parent if str(target.parent) else ".", option=option, foreign=lambda p: [])
    return target


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def write_folder(
    target: Path,
    write: Callable[[Path], None],
    *,
    option: str = "--out",
    keep: tuple[str, ...] = (),
    mode: int | None = None,
) -> Path:
    """Fill a temporary sibling of *target* with ``write(tmp)``, then rename it to *target*.

    The caller checked *target* with :func:`check_output`. Any failure removes the temporary
    folder; an :class:`OSError` (a full disk, a read-only folder) becomes a one-line
    ParameterError naming *option*.
    """
    tmp: Path | None = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
        write(tmp)
        if mode is not None:
            tmp.chmod(mode)
        replace_dir(tmp, target, keep=keep)
    except OSError as exc:
        raise ParameterError(
            f"{option} must be a writable folder with free space, got {describe_path(target)} "
            f"({_why(exc)})"
        ) from None
    finally:
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return target


def remove_temporaries(folder: Path) -> None:
    """Delete the workbench's temporaries in *folder* (see :data:`TEMPORARY`), nothing else."""
    if not folder.is_dir():
        return
    for leftover in folder.iterdir():
        if not TEMPORARY.match(leftover.name):
            continue
        if leftover.is_dir() and not leftover.is_symlink():
            shutil.rmtree(leftover, ignore_errors=True)
        else:
            leftover.unlink(missing_ok=True)


def replace_dir(new: Path, target: Path, keep: tuple[str, ...] = ()) -> None:
    """Move folder *new* to *target*, replacing an existing *target* as atomically as possible.

    Entries named in *keep* that exist in the old *target* but not in *new* are carried over.
    """
    if target.exists():
        for name in keep:
            if (target / name).exists() and not (new / name).exists():
                os.replace(target / name, new / name)
        old = target.with_name(f".{target.name}.old.{os.getpid()}")
        os.replace(target, old)
        os.replace(new, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(new, target)


def atomic_write_bytes(path: str | Path, payload: bytes) -> Path:
    """Write a file via a temporary sibling and a rename: readers never see a partial file.

    A failed write (e.g. a full disk) removes the temporary file and raises a one-line
    ParameterError naming the file.
    """
    return atomic_write_files({Path(path): payload})[0]


def atomic_write_files(files: dict[Path, bytes], *, mode: int | None = None) -> list[Path]:
    """Write several files that belong together, each via a temporary sibling and a rename.

    Every payload is written to its temporary first; only when all of them are on disk are
    they renamed into place (a rename needs no free space), so a failed write (e.g. a full
    disk) leaves every previous file as it was, removes the temporaries and raises a one-line
    ParameterError naming the file. *mode* (e.g. ``0o644``) is set before the rename.
    """
    written: dict[Path, str] = {}
    current: Path | None = None
    try:
        for path, payload in files.items():
            current = Path(path)
            current.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{current.name}.", dir=current.parent)
            written[current] = tmp
            with os.fdopen(fd, "wb") as handle:
                handle.write(payload)
            if mode is not None:
                os.chmod(tmp, mode)
        for path, tmp in list(written.items()):
            current = path
            os.replace(tmp, path)
            del written[path]
    except OSError as exc:
        if exc.errno not in ENVIRONMENT_ERRNO or current is None:
            raise
        raise ParameterError(
            f"{describe_path(current)} must be writable, with free space ({_why(exc)})"
        ) from None
    finally:
        for tmp in written.values():
            Path(tmp).unlink(missing_ok=True)
    return [Path(path) for path in files]


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))
