"""Export the symbolic models: CasADi Functions, generated C code, MATLAB ``.mat`` and JSON.

``workbench export [STUDY] --format casadi|c|mat|json --out DIR`` writes into ``DIR``:

``casadi``  the Functions of :func:`export_functions`, each saved with ``Function.save`` as
            ``<name>.casadi`` (load with ``casadi.Function.load``);
``c``       the same Functions as C from CasADi's code generator, ``<name>.c`` + ``<name>.h``, the
            file named after its Function (compile into a shared library, load with
            ``casadi.external(name, lib)`` or call the C API directly);
``mat``     the matrices of :func:`export_matrices` in ``matrices.mat`` (``scipy.io.savemat``);
``json``    the same matrices in ``matrices.json`` with the study metadata (name, hash, the
            package versions, git commit) and the study's values;

and in every case a ``README.md`` (what each file is and how to load it from MATLAB, Python and
C, :mod:`workbench.export.readme`) and a ``manifest.json``. This module writes the files; the
Functions and matrices are built by :mod:`workbench.export.symbolic` (its public names are
importable from here too).

The folder is written atomically: everything goes into a temporary sibling folder that is renamed
to ``DIR`` at the end, so an error leaves no partial output (and an earlier export survives).
An existing ``DIR`` is only replaced if it is empty or holds nothing but an earlier export (the
files its manifest lists): see :func:`workbench.results.outputs.check_output`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from workbench.errors import ParameterError
from workbench.export.readme import MANIFEST, readme
from workbench.export.symbolic import (
    BLOCK_STEPS,
    block_steps,
    closed_loop,
    export_functions,
    export_matrices,
    horizon_steps,
    simulate_chained,
)
from workbench.results.outputs import check_output, only, write_folder
from workbench.results.record import Result, git_commit, to_jsonable, versions
from workbench.study.model import Study

__all__ = [
    "BLOCK_STEPS",
    "FORMATS",
    "MANIFEST",
    "MANIFEST_KIND",
    "block_steps",
    "export_functions",
    "export_matrices",
    "export_models",
    "horizon_steps",
    "not_exported",
    "readme",
    "simulate_chained",
    "write_export",
]

FORMATS = ("casadi", "c", "mat", "json")
MANIFEST_KIND = "beam-workbench export"


def _signature(f: ca.Function) -> dict[str, Any]:
    def sizes(n: int, name: Any, size: Any) -> list[dict[str, Any]]:
        return [{"name": name(i), "shape": list(size(i))} for i in range(n)]

    return {
        "inputs": sizes(f.n_in(), f.name_in, f.size_in),
        "outputs": sizes(f.n_out(), f.name_out, f.size_out),
    }


def _write_casadi(folder: Path, functions: dict[str, ca.Function]) -> list[str]:
    names = []
    for name, f in functions.items():
        f.save(str(folder / f"{name}.casadi"))
        names.append(f"{name}.casadi")
    return names


def _write_c(folder: Path, functions: dict[str, ca.Function]) -> list[str]:
    names = []
    for name, f in functions.items():
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
        gen.add(f)
        gen.generate(str(folder) + "/")
        names += [f"{name}.c", f"{name}.h"]
    return names


def _write_mat(folder: Path, mats: dict[str, np.ndarray], study: Study) -> list[str]:
    from scipy.io import savemat

    payload: dict[str, Any] = dict(mats)
    payload["study_name"] = study.name
    payload["study_hash"] = study.hash
    savemat(str(folder / "matrices.mat"), payload, do_compression=True, oned_as="column")
    return ["matrices.mat"]


def _write_json(folder: Path, mats: dict[str, np.ndarray], study: Study) -> list[str]:
    doc = {
        "study": study.name,
        "study_hash": study.hash,
        "versions": versions(),
        "git_commit": git_commit(),
        "matrices": {k: {"shape": list(v.shape), "data": v.tolist()} for k, v in mats.items()},
        "study_values": study.model_dump(mode="json"),
    }
    (folder / "matrices.json").write_text(json.dumps(to_jsonable(doc), indent=1, allow_nan=False))
    return ["matrices.json"]


def not_exported(folder: Path) -> list[str]:
    """The entries of *folder* that are not part of an earlier export (its manifest's files)."""
    try:
        doc = json.loads((folder / MANIFEST).read_text())
        files = doc.get("files", []) if isinstance(doc, dict) else []
    except (OSError, ValueError):
        files = []
    names = [f for f in files if isinstance(f, str)] + ["README.md"]
    return only(names, MANIFEST, MANIFEST_KIND)(folder)


def write_export(*, study: Study, fmt: str, out: str | Path) -> Result:
    """Export the study's models in format *fmt* into folder *out* (atomically).

    Parameters
    ----------
    study : Study
        The study.
    fmt : {"casadi", "c", "mat", "json"}
        Export format (see the module docstring).
    out : str or Path
        Target folder; created, or replaced if empty or an earlier export.

    Returns
    -------
    Result
        ``kind="export"``; ``data["files"]``: the paths written (inside *out*), plus
        ``format``, ``out`` and the ``functions`` signatures or ``matrices`` shapes.

    Raises
    ------
    ParameterError
        Unknown format, or *out* not usable.
    """
    if fmt not in FORMATS:
        raise ParameterError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    target = check_output(out, foreign=not_exported)
    info: dict[str, Any] = {}
    names: list[str] = []

    def write(tmp: Path) -> None:
        if fmt in ("casadi", "c"):
            functions = export_functions(study)
            names.extend((_write_casadi if fmt == "casadi" else _write_c)(tmp, functions))
            info["functions"] = {k: _signature(f) for k, f in functions.items()}
            info["loop_states"] = list(closed_loop(study, "mrac_smc", "design").state_labels)
        else:
            mats = export_matrices(study)
            names.extend((_write_mat if fmt == "mat" else _write_json)(tmp, mats, study))
            info["matrices"] = {k: list(v.shape) for k, v in mats.items()}
        names.extend(["README.md", MANIFEST])
        (tmp / "README.md").write_text(readme(study, fmt, info))
        manifest = {
            "kind": MANIFEST_KIND,
            "format": fmt,
            "study": study.name,
            "study_hash": study.hash,
            "files": names,
            **info,
        }
        (tmp / MANIFEST).write_text(json.dumps(to_jsonable(manifest), indent=1))

    # mode: mkdtemp makes the folder private; an export is meant to be shared
    write_folder(target, write, mode=0o755)
    data = {"format": fmt, "out": str(target), "files": [str(target / n) for n in names], **info}
    return Result.create("export", data, study_name=study.name, study_hash=study.hash)


def export_models(study: Study, *, fmt: str, out: str | Path) -> list[Path]:
    """Export the study's symbolic models into folder *out*; the files written.

    The files of :func:`write_export` (whose Result also holds the signatures and shapes).

    Parameters
    ----------
    study : Study
        The study.
    fmt : {"casadi", "c", "mat", "json"}
        Export format (see the module docstring).
    out : str or Path
        Target folder; created, or replaced if empty or an earlier export.

    Returns
    -------
    list of Path
        Every file written, inside *out*.

    Examples
    --------
    >>> import tempfile, workbench as wb
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     files = wb.export_models(wb.load_study(), fmt="json", out=folder)
    ...     print(sorted(p.name for p in files))
    ['README.md', 'manifest.json', 'matrices.json']
    """
    return [Path(f) for f in write_export(study=study, fmt=fmt, out=out).data["files"]]
