"""``workbench bench --only prove``: the KYP check and the whole ``prove`` command, timed.

The workbench side is :func:`workbench.verify.lmi.kyp_lmi` (two solvers on scaled data, numpy
re-check, certificates) on the paper's non-strict rel-deg-2 condition; the peer is the plain
textbook formulation, one cvxpy solve with the default solver on the unscaled matrices
(``P >= 1e-6 I``, ``P A + A^T P <= 0``, ``P B_1 = C_c``). Both returned P are put through the
same numpy re-check. ``prove_s`` is the wall time of every claim (target: under 10 s).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import cvxpy as cp
import numpy as np

from workbench.study.model import load_study
from workbench.verify.claims import prove
from workbench.verify.context import ProofContext
from workbench.verify.lmi import kyp_lmi, recheck


def _peer(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple[str, np.ndarray | None]:
    n = A.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    cons = [P >> 1e-6 * np.eye(n), -(P @ A + A.T @ P) >> 0, P @ B == C]
    prob = cp.Problem(cp.Minimize(0), cons)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prob.solve()
        except cp.error.SolverError as exc:
            return f"solver_error: {exc}", None
    return str(prob.status), P.value


def prove_speed(repeats: int = 3) -> dict[str, Any]:
    """Time the KYP check against the plain cvxpy formulation, and the whole prove command.

    Returns ``{workbench_s, peer, peer_s, ratio, ...}`` (``ratio = peer_s / workbench_s``;
    best of ``repeats``), with both verdicts and ``prove_s``.
    """
    study = load_study()
    ctx = ProofContext(study)
    sys = ctx.sys_b1
    wb, peer = [], []
    result = kyp_lmi(sys, strict=False)  # warm-up (imports, cvxpy canonicalisation caches)
    peer_status, peer_P = "", None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = kyp_lmi(sys, strict=False)
        wb.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        peer_status, peer_P = _peer(sys.A, sys.B, sys.C)
        peer.append(time.perf_counter() - t0)
    peer_check = recheck(sys, peer_P, strict=False) if peer_P is not None else {"passes": False}
    t0 = time.perf_counter()
    claims = prove(study)
    prove_s = time.perf_counter() - t0
    return {
        "workbench_s": min(wb),
        "peer": "cvxpy default solver, unscaled, no re-check",
        "peer_s": min(peer),
        "ratio": min(peer) / min(wb),
        "workbench_verdict": result.verdict,
        "peer_status": peer_status,
        "peer_P_passes_recheck": bool(peer_check.get("passes")),
        "prove_s": prove_s,
        "prove_claims": len(claims),
        "prove_under_10_s": prove_s < 10.0,
    }
