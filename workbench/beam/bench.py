"""Benchmark: first three modes of a 1000-element beam, sparse workbench against dense LAPACK."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg as sla

from workbench.beam.fem import BeamModel, sparse_matrices
from workbench.beam.modal import eigen
from workbench.study import load_study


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
