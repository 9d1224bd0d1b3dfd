"""Certificates shared by the steps of one ``workbench run``: each is computed once.

Two steps of a run certify the same problem: ``worstcase-bounds`` and ``worstcase-mrac_smc``
both certify ``mrac_smc`` on the study's plant at ``worstcase.dbar`` (about 10-20 s each), in
separate processes. While a run computes its steps, :func:`run_folder` names a folder in the
run's ``results/``. :func:`certify_shared` then computes a certificate under an exclusive lock
on its key and saves it there; a step asking for the same key later, or while it is being
computed, waits for the lock and reads it back.

The key is the study's content hash, the problem's settings that the certificate depends on
(controller, objective, plant, ``dbar``, horizon, drift reference) and the code version
(:func:`workbench.results.store.code_version`), so only the very same computation is shared.
The folder is emptied when a run starts and removed when it ends: nothing is shared across
runs, and a cold run stays cold. Outside a run (no folder named) every call computes.

Beneath the run's folder sits a persistent certificate cache, ``$WORKBENCH_CACHE/certificates``
(default ``~/.cache/beam-workbench/certificates``, beside the JIT cache), which makes every run
after the first fast, and a study that shares a loop with another one. Its key
(:func:`persistent_key`) is the problem's numbers (every number and setting of the
:class:`~workbench.worstcase.problem.WorstCaseProblem`: the loop's setup, plant matrices and
initial state, ``dbar``, horizon, grid, objective, reference), the code version and the method
(:func:`~workbench.worstcase.certify.dispatch.certify_bound`); nothing else enters a
certificate. It is capped like the JIT cache: after a write the least recently used entries
(a hit refreshes an entry's time) are deleted until the folder holds at most
``$WORKBENCH_CACHE_MAX_MB`` megabytes; ``0`` turns it off. Deleting the folder is always safe.
A folder that cannot be written (read-only, full disk) means: run without it, with one warning.

Every entry, in either folder, is one header line ``sha256:<digest> size:<bytes> key:<key>``
and then the payload (the pickled certificate); the header is written with the payload in one
atomic rename. Before use the size, the digest and the key are checked, and an entry that fails
(truncated, overwritten, edited, another key's) is computed again, with one
:class:`~workbench.errors.WorkbenchWarning` per entry.

Why a verified entry is a proven certificate without proving it again: an entry is written only
by this code (the code version is in the key) and only with what
:func:`~workbench.worstcase.certify.dispatch.certify_bound` returned, and that returns
``certified`` only after its own independent re-check passed (the re-check's verdict and what it
checked are in the certificate's ``details``, and are stored with it). The digest and size then
show that the bytes read are the bytes written, and the key that they were written for this very
problem. Changing an entry's bytes so that the digest still matches needs write access to the
cache folder, which is write access to the user's own files (the code included); the cache
guards against damage, not against its owner.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import pickle
import shutil
import warnings
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from workbench.errors import ParameterError, WorkbenchWarning
from workbench.worstcase.certify.certificate import BoundCertificate

#: Environment variable naming the folder of the running ``workbench run`` (inherited by the
#: forked step processes).
ENV = "WORKBENCH_RUN_CERTIFICATES"
#: Sub-folder of ``$WORKBENCH_CACHE`` holding the persistent certificate cache.
CACHE_SUBDIR = "certificates"
SUFFIX = ".cert"
#: Problem fields that are not numbers of the problem: CasADi functions built from the
#: numbers by the code, and the build's own timing.
NOT_NUMBERS = frozenset(
    {"simulator", "fast_factory", "plain_factory", "extra", "rhs", "compensator"}
)
_WARNED: set[str] = set()


def _warn_once(what: str, message: str) -> None:
    if what not in _WARNED:
        _WARNED.add(what)
        warnings.warn(message, WorkbenchWarning, stacklevel=4)


@contextlib.contextmanager
def run_folder(folder: Path) -> Iterator[Path]:
    """Share certificates through *folder* (emptied now, removed at the end) inside the block."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    old = os.environ.get(ENV)
    os.environ[ENV] = str(folder)
    try:
        yield folder
    finally:
        if old is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = old
        shutil.rmtree(folder, ignore_errors=True)


def certificate_key(study_hash: str, problem: Any) -> str:
    """The key of *problem*'s certificate, for a problem built from the study *study_hash*."""
    from workbench.results.store import code_version

    parts = {
        "study": study_hash,
        "controller": problem.controller,
        "objective": problem.objective,
        "plant": problem.plant_name,
        "dbar": float(problem.dbar),
        "horizon": float(problem.horizon),
        "drift_from": problem.drift_from,
        "code": code_version(),
    }
    text = json.dumps(parts, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def certify_shared(study_hash: str, problem: Any) -> BoundCertificate:
    """:func:`~workbench.worstcase.certify.dispatch.certify_bound` of *problem*, once per run and
    key.

    Parameters
    ----------
    study_hash
        Content hash of the study *problem* was built from by
        :func:`~workbench.worstcase.problem.build_problem` (from the study alone: no loop or
        simulator given), so that the key determines the certificate.
    problem
        The :class:`~workbench.worstcase.problem.WorstCaseProblem`.
    """
    cert = _shared(study_hash, problem, wait=True)
    assert cert is not None  # waiting always ends with a certificate
    return cert


def try_certify_shared(study_hash: str, problem: Any) -> BoundCertificate | None:
    """:func:`certify_shared`, or None at once when another step is computing it right now.

    The caller can do other work first and ask again with :func:`certify_shared`.
    """
    return _shared(study_hash, problem, wait=False)


def _shared(study_hash: str, problem: Any, *, wait: bool) -> BoundCertificate | None:
    folder = os.environ.get(ENV)
    if not folder or not Path(folder).is_dir():
        return _persistent(problem)
    key = certificate_key(study_hash, problem)
    path = Path(folder) / f"{key}.pickle"
    with open(Path(folder) / f"{key}.lock", "a+") as lock:
        try:  # released when this process ends, too
            fcntl.flock(lock, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return None
        try:
            if path.is_file():
                saved = _read(path, key)
                if saved is not None:
                    return saved
                _warn_once(
                    str(path), f"the shared certificate {path.name} is damaged; recomputing it"
                )
            cert = _persistent(problem)
            with contextlib.suppress(Exception):  # not saved: a later request computes it again
                _write(path, key, cert)
            return cert
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def cache_folder() -> Path:
    """``$WORKBENCH_CACHE/certificates`` or ``~/.cache/beam-workbench/certificates``."""
    root = os.environ.get("WORKBENCH_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "beam-workbench"
    return base / CACHE_SUBDIR


def _numbers(obj: Any) -> Any:
    """*obj* as plain JSON data, exactly (floats by their shortest repr, which round-trips).

    Raises TypeError for anything that is not numbers, strings, containers or dataclasses of
    them: such a problem gets no persistent key rather than a key that might miss a number.
    """
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    if isinstance(obj, Fraction):
        return f"{obj.numerator}/{obj.denominator}"
    if isinstance(obj, np.generic):
        return _numbers(obj.item())
    if isinstance(obj, np.ndarray):
        return {"shape": list(obj.shape), "dtype": str(obj.dtype), "v": _numbers(obj.tolist())}
    if isinstance(obj, dict):
        return {str(k): _numbers(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, list | tuple):
        return [_numbers(v) for v in obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    elif isinstance(obj, SimpleNamespace):
        fields = dict(vars(obj))
    else:
        raise TypeError(f"not a number of the problem: {type(obj).__name__}")
    out = {k: _numbers(v) for k, v in sorted(fields.items()) if k not in NOT_NUMBERS}
    return {"type": type(obj).__name__, **out}


def persistent_key(problem: Any) -> str | None:
    """The persistent cache's key of *problem* (see the module docstring), None without one.

    The CasADi functions of the problem and its loop are not numbers and are left out: they are
    built by the code from the numbers that are in the key, which holds for a problem built from
    a study by :func:`~workbench.worstcase.problem.build_problem` (what :func:`certify_shared`
    asks for), not for a loop assembled by hand with a right-hand side of its own.
    """
    from workbench.results.store import code_version

    try:
        numbers = _numbers(problem)
    except TypeError:
        return None
    text = json.dumps(
        {"problem": numbers, "code": code_version(), "method": "certify_bound"},
        sort_keys=True,
        allow_nan=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _persistent(problem: Any) -> BoundCertificate:
    """:func:`~workbench.worstcase.certify.dispatch.certify_bound` of *problem* through the
    persistent cache (read, verified; else computed and written, then the cache pruned)."""
    from workbench.sim.jit.folder import cache_cap_bytes
    from workbench.worstcase.certify.dispatch import certify_bound

    cap = cache_cap_bytes()
    key = persistent_key(problem) if cap > 0 else None
    if key is None:
        return certify_bound(problem)
    folder = cache_folder()
    path = folder / f"{key}{SUFFIX}"
    try:
        present = path.is_file()
    except OSError:  # an unreadable folder: a miss
        present = False
    if present:
        saved = _read(path, key)
        if saved is not None:
            with contextlib.suppress(OSError):  # most recently used: the last to be pruned
                os.utime(path)
            return saved
        _warn_once(str(path), f"the cached certificate {path.name} is damaged; recomputing it")
    cert = certify_bound(problem)
    try:
        _write(path, key, cert)
    except Exception as exc:  # read-only, full, not picklable: the certificate stands
        reason = str(exc) if isinstance(exc, OSError | ParameterError) else type(exc).__name__
        _warn_once(
            f"unwritable {folder}",
            f"the certificate cache {folder} cannot be written ({reason}); running without it",
        )
        return cert
    with contextlib.suppress(OSError):
        prune(folder, cap)
    return cert


def prune(folder: Path, cap_bytes: int) -> list[Path]:
    """Delete the least recently used entries of *folder* until it holds at most *cap_bytes*."""
    from workbench.runtime.lru import evict_least_recent

    return evict_least_recent(folder.glob(f"*{SUFFIX}"), cap_bytes)


def _write(path: Path, key: str, cert: BoundCertificate) -> None:
    """Write *cert* under *key* to *path* atomically, with its digest and size (header line)."""
    from workbench.results.outputs import atomic_write_bytes

    payload = pickle.dumps(cert)
    digest = hashlib.sha256(payload).hexdigest()
    head = f"sha256:{digest} size:{len(payload)} key:{key}\n".encode()
    atomic_write_bytes(path, head + payload)


def _read(path: Path, key: str | None = None) -> BoundCertificate | None:
    """The certificate saved at *path* for *key*, or None when its size, digest, key or payload
    is wrong."""
    with contextlib.suppress(Exception):  # unreadable, cut short, not a certificate
        head, payload = path.read_bytes().split(b"\n", 1)
        fields = dict(part.split(":", 1) for part in head.decode("ascii").split(" "))
        if key is not None and fields.get("key") != key:
            return None
        if int(fields["size"]) != len(payload):
            return None
        if fields["sha256"] != hashlib.sha256(payload).hexdigest():
            return None
        cert = pickle.loads(payload)
        if isinstance(cert, BoundCertificate):
            return cert
    return None
