"""Results: JSON-able data + named arrays + provenance, saved as ``result.json`` + ``arrays.npz``.

Every command returns a :class:`Result`. Saving is atomic (a temporary folder beside the target,
then a rename: :func:`~workbench.results.outputs.write_folder`), so an interrupted save never
leaves a half-written result behind, and an earlier result at the same place survives until the
new one is complete. Nothing is pickled. Which folders a command may write, and the atomic
writes, are :mod:`workbench.results.outputs`.
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import os
import platform
import subprocess
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import ParameterError
from workbench.results.outputs import check_output, write_folder

SCHEMA = 1
#: The files of a saved result, in the order its digest reads them.
SAVED_FILES = ("result.json", "arrays.npz")


def read_saved(folder: Path) -> dict[str, bytes]:
    """The bytes of each of a saved result's :data:`SAVED_FILES` (OSError where one is absent
    or unreadable)."""
    return {name: (folder / name).read_bytes() for name in SAVED_FILES}


#: zlib level of ``arrays.npz``: the simulations' float traces shrink about as much at 1 as at
#: numpy's 6 (12.04 against 11.92 MB for the 28.8 MB of a scenario), in 65 % of the time.
NPZ_LEVEL = 1


def write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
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


class SavedArrays(Mapping[str, np.ndarray]):
    """The arrays of a saved result, each decompressed from the archive's bytes when first read.

    :meth:`Result.parse` with ``lazy=True`` (the report's verified loads,
    :func:`~workbench.results.store.load_verified`): a report whose figures are drawn already
    reads the data of every result and none of its arrays, and decompressing them all took
    0.45 of the 0.55 s of loading a paper-study run (390 arrays, the scenarios' traces most of
    them), measured. The archive's directory is read at once (and kept, over the bytes in
    memory), so an archive that is not one is refused when it is loaded, as before.
    """

    def __init__(self, payload: bytes) -> None:
        archive = np.load(io.BytesIO(payload), allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ValueError("arrays.npz is not an npz archive")
        self._archive = archive
        self._names = tuple(archive.files)
        self._read: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._read:
            if name not in self._names:
                raise KeyError(name)
            self._read[name] = self._archive[name]
        return self._read[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


@dataclass(frozen=True)
class Result:
    """The outcome of one command: ``kind`` (e.g. ``"simulate"``), ``data`` and ``arrays``."""

    kind: str
    data: dict[str, Any]
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)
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
            payloads = read_saved(folder)
        except OSError as exc:
            raise ParameterError(
                f"result folder {str(folder)!r} must hold a valid saved result, got: {exc}"
            ) from None
        return cls.parse(folder, payloads)

    @classmethod
    def parse(
        cls, folder: str | Path, payloads: Mapping[str, bytes], *, lazy: bool = False
    ) -> Result:
        """The result whose :data:`SAVED_FILES` hold *payloads* (their bytes, read from
        *folder*, which error messages name); a corrupt one raises ParameterError. With *lazy*,
        each array is decompressed when first read (:class:`SavedArrays`)."""
        try:
            doc = json.loads(payloads["result.json"])
            arrays: Mapping[str, np.ndarray]
            if lazy:
                arrays = SavedArrays(payloads["arrays.npz"])
            else:
                with np.load(io.BytesIO(payloads["arrays.npz"]), allow_pickle=False) as npz:
                    arrays = {k: npz[k] for k in npz.files}
            if doc.get("schema") != SCHEMA:
                raise ValueError(f"schema {doc.get('schema')!r}, expected {SCHEMA}")
            return cls(kind=doc["kind"], data=doc["data"], arrays=arrays, meta=doc["meta"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ParameterError(
                f"result folder {str(folder)!r} must hold a valid saved result, got: {exc}"
            ) from None
