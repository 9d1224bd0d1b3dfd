"""Output locations: which folders and files a command may write or replace, and atomic writes.

Every output location a command writes (``--out`` of simulate, worstcase, export, run and report)
goes through :func:`check_output` before any work and again when written: a folder is only
created, or replaced when everything in it is something the workbench writes there (a saved
result, an export, a report); a user's files are never deleted or overwritten, the command
refuses with one line instead. Write failures (a full disk, a read-only folder) become a
one-line :class:`~workbench.errors.ParameterError`, and the temporary files are removed.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from workbench.errors import ENVIRONMENT_ERRNO, ParameterError, describe, describe_path

#: Files of a saved result (and its figures folder, see :meth:`Result.save`).
RESULT_FILES = ("result.json", "arrays.npz", "figures")
#: Names of the temporary files and folders the workbench writes before a rename:
#: ``.<name>.<8 random characters>`` (tempfile), ``.<name>.old.<pid>`` (a replaced folder).
TEMPORARY = re.compile(r"^\.(.+\.(old\.\d+|[A-Za-z0-9_]{8})|write-test\.[A-Za-z0-9_]{8})$")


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
