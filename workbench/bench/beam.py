"""Benchmarks of the beam: the modal solve of a 1000-element mesh, and ``workbench modes`` on it."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as sla

from workbench.beam.fem import BeamModel, sparse_matrices
from workbench.beam.modal import eigen
from workbench.study.model import load_study


def modal_1000_elements(elements: int = 1000, modes: int = 3) -> dict[str, Any]:
    """Time assembly + sparse shift-invert eigensolve against ``scipy.linalg.eigh`` (dense).

    Both solve the same matrices (with patches) in the same run; the peer is timed on the
    eigensolve alone, the workbench on assembly and eigensolve. ``max_rel_freq_diff`` is large
    because dense LAPACK on :math:`(K, M)` loses the lowest modes of so fine a mesh;
    ``max_rel_freq_diff_dense_inverse`` compares with LAPACK on :math:`(M, K)` instead.
    """
    model = BeamModel.from_study(load_study(), elements=elements)
    sparse_matrices(model)  # warm-up: the element Function and its map are built once
    t0 = time.perf_counter()
    fem = sparse_matrices(model)
    w_wb, _ = eigen(fem.M, fem.K, modes, method="sparse")
    workbench_s = time.perf_counter() - t0
    K, M = fem.K.toarray(), fem.M.toarray()
    t0 = time.perf_counter()
    lam = sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, modes - 1])
    peer_s = time.perf_counter() - t0
    w_peer = np.sqrt(lam)
    # the same LAPACK driver on the inverse problem M phi = (1/lambda) K phi, which keeps the
    # lowest modes' relative accuracy (the direct form loses it to the 1e13 eigenvalue spread)
    n = K.shape[0]
    t0 = time.perf_counter()
    mu = sla.eigh(M, K, eigvals_only=True, subset_by_index=[n - modes, n - 1])
    inverse_s = time.perf_counter() - t0
    w_inverse = np.sort(1.0 / np.sqrt(mu))
    return {
        "workbench_s": workbench_s,
        "peer": "scipy.linalg.eigh (dense)",
        "peer_s": peer_s,
        "ratio": peer_s / workbench_s,
        "max_rel_freq_diff": float(np.max(np.abs(w_wb - w_peer) / w_peer)),
        "dense_inverse_s": inverse_s,
        "max_rel_freq_diff_dense_inverse": float(np.max(np.abs(w_wb - w_inverse) / w_inverse)),
        "elements": elements,
        "hz": list(w_wb / (2 * np.pi)),
    }


#: ``workbench modes --elements 1000`` should answer within this many seconds (DESIGN.md).
MODES_TARGET_S = 3.0

_PEER_SCRIPT = """
import numpy as np, scipy.sparse.linalg as spla
from workbench.beam.fem import BeamModel, sparse_matrices
from workbench.study.model import load_study
study = load_study()
for patches in (False, True):
    fem = sparse_matrices(BeamModel.from_study(study, elements={elements}, with_patches=patches))
    lam = spla.eigsh(fem.K, k=3, M=fem.M, sigma=0.0, return_eigenvectors=False)
    print(np.sort(np.sqrt(lam)) / (2 * np.pi))
"""


def _child(args: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of a fresh Python process running *args*."""
    import os
    import resource
    import subprocess
    import sys

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, *args],
        check=True,
        stdout=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def modes_command_1000(elements: int = 1000) -> dict[str, Any]:
    """``workbench modes --elements 1000 --json`` in a fresh process, against a hand-written peer.

    The peer is the bare minimum a user would write, also in a fresh process: the same
    1000-element matrices, bare and with patches, and the three lowest frequencies of each by
    ARPACK shift-invert (``scipy.sparse.linalg.eigsh``; dense LAPACK takes about 20 s of CPU
    here). The command does that and more (the plants, the convergence study, the calibration
    report on the converged mesh, the mode shapes), so the ratio stays below 1. ``cpu_s`` is the
    command's user + system time, less sensitive to a busy machine than ``workbench_s``.
    """
    workbench_s, cpu_s = _child(["-m", "workbench", "modes", "--elements", str(elements), "--json"])
    peer_s, peer_cpu_s = _child(["-c", _PEER_SCRIPT.format(elements=elements)])
    return {
        "workbench_s": workbench_s,
        "cpu_s": cpu_s,
        "peer": "fresh process: FEM matrices + scipy.sparse.linalg.eigsh, bare and patched",
        "peer_s": peer_s,
        "peer_cpu_s": peer_cpu_s,
        "ratio": peer_s / workbench_s,
        "target_s": MODES_TARGET_S,
        "within_target": workbench_s <= MODES_TARGET_S,
        "elements": elements,
    }
