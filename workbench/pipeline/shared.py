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

An entry is the SHA-256 of its payload on the first line, then the payload; the digest is
checked before the payload is read back, and an entry that fails the check (truncated,
overwritten, edited) is computed again, with one :class:`~workbench.errors.WorkbenchWarning`.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import pickle
import shutil
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchWarning
from workbench.worstcase.certify.certificate import BoundCertificate

#: Environment variable naming the folder of the running ``workbench run`` (inherited by the
#: forked step processes).
ENV = "WORKBENCH_RUN_CERTIFICATES"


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
    from workbench.results.record import atomic_write_bytes
    from workbench.worstcase.certify.dispatch import certify_bound

    folder = os.environ.get(ENV)
    if not folder or not Path(folder).is_dir():
        return certify_bound(problem)
    key = certificate_key(study_hash, problem)
    path = Path(folder) / f"{key}.pickle"
    with open(Path(folder) / f"{key}.lock", "a+") as lock:
        try:  # released when this process ends, too
            fcntl.flock(lock, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return None
        try:
            if path.is_file():
                saved = _read(path)
                if saved is not None:
                    return saved
                warnings.warn(
                    f"the shared certificate {path.name} is damaged; recomputing it",
                    WorkbenchWarning,
                    stacklevel=3,
                )
            cert = certify_bound(problem)
            with contextlib.suppress(Exception):  # not saved: a later request computes it again
                payload = pickle.dumps(cert)
                digest = hashlib.sha256(payload).hexdigest().encode()
                atomic_write_bytes(path, b"sha256:" + digest + b"\n" + payload)
            return cert
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _read(path: Path) -> BoundCertificate | None:
    """The certificate saved at *path*, or None when its digest or its payload is wrong."""
    with contextlib.suppress(Exception):  # unreadable, cut short, not a certificate
        head, payload = path.read_bytes().split(b"\n", 1)
        if head == b"sha256:" + hashlib.sha256(payload).hexdigest().encode():
            cert = pickle.loads(payload)
            if isinstance(cert, BoundCertificate):
                return cert
    return None
