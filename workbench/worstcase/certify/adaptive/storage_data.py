r"""The storage LMIs of :mod:`~workbench.worstcase.certify.adaptive.dissipation` as CLARABEL's
conic data, assembled directly from the model's matrices.

CLARABEL solves :math:`\min q^T x` subject to :math:`A x + s = b`, :math:`s \in K`. For one
storage LMI (shape ``(n, m, N)``: states, inputs, storage pieces) the variables are, in order,

* the upper triangles of :math:`P_0, \dots, P_N` (column by column, ``n (n + 1) / 2`` each),
* the multipliers :math:`\lambda_{j,k}` (``N x m``, row by row),
* :math:`\nu_0, \dots, \nu_N` and the objective's epigraph variable :math:`\beta`,
* with a constraint on :math:`\psi` (``constrained``), the multipliers :math:`\mu_0, \dots,
  \mu_{N-1}` of its S-procedure, one per piece,

and the cone :math:`K` is, in order,

* the nonnegative orthant: :math:`\lambda \ge 0`, :math:`\nu \ge 0`, and
  :math:`\beta \ge \sum_{i \le j} h\,\lambda_i^T U^2 + X^2\nu_{j+1}` for every ``j < N``,
  :math:`\beta \ge X^2 \nu_0`; with ``constrained`` also :math:`\mu \ge 0`;
* for each piece ``j`` and each of its ends :math:`e \in \{j, j + 1\}`:
  :math:`-\mathrm{margin}\,I - M - L_j(P_e) \succeq 0`, with
  :math:`L_j(P_e) = \begin{bmatrix}\dot P_j + A^T P_e + P_e A & P_e B \\ B^T P_e &
  -\mathrm{diag}(\lambda_j)\end{bmatrix}` and :math:`\dot P_j = (P_{j+1} - P_j)/h`
  (with ``constrained``, :math:`L_j + \mu_j G_j` for the quadratic form :math:`G_j` of the
  constraint on piece ``j``);
* for each node ``j``: :math:`P_j + \nu_j P_L - \mathrm{margin}\,I \succeq 0`.

A symmetric matrix enters a PSD cone as CLARABEL's ``PSDTriangleConeT`` vector: its upper
triangle column by column, the entries off the diagonal times :math:`\sqrt 2`.

This is the problem that the cvxpy formulation (:class:`~workbench.worstcase.certify.adaptive.
storage_program.Program`) hands CLARABEL, without cvxpy's canonicalisation (0.2 to 0.4 s per shape
and thread) and its unpacking at every solve. Nothing here is part of the proof: every answer is
screened in floats and checked in exact arithmetic
(:func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sps

__all__ = ["SOLVED", "Solution", "StorageShape", "svec"]

#: CLARABEL's statuses whose answer is kept (cvxpy's ``optimal`` and ``optimal_inaccurate``);
#: any other is a failed attempt.
SOLVED = ("Solved", "AlmostSolved")
_SQRT2 = math.sqrt(2.0)


def _triangle(q: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the upper triangle of a ``q x q`` matrix, column by column."""
    pairs = [(r, c) for c in range(q) for r in range(c + 1)]
    return np.array([p[0] for p in pairs], int), np.array([p[1] for p in pairs], int)


def svec(S: np.ndarray) -> np.ndarray:
    """CLARABEL's vector of the symmetric matrix *S* (or of each matrix of a stack)."""
    rows, cols = _triangle(S.shape[-1])
    return np.where(rows == cols, 1.0, _SQRT2) * S[..., rows, cols]


@dataclass(frozen=True)
class Solution:
    """One CLARABEL answer: its status, the unpacked ``P`` (``(N + 1, n, n)``), ``lam``
    (``(N, m)``) and ``nu`` (``(N + 1,)``), the iterations it took, and ``mu`` (``(N,)``) of a
    constrained shape (None otherwise)."""

    status: str
    P: np.ndarray
    lam: np.ndarray
    nu: np.ndarray
    iterations: int
    mu: np.ndarray | None = None


class StorageShape:
    r"""The fixed part of the conic data of one shape ``(n, m, N)``: variable layout, cones and
    the basis of the symmetric matrices. It holds no model and no answer, so one instance
    serves every model, weight and thread (read only). *constrained* adds the multipliers
    :math:`\mu_j` of a constraint on :math:`\psi` (its forms given to :meth:`data`); without
    it the data are those of the plain LMIs, entry for entry."""

    def __init__(self, n: int, m: int, N: int, constrained: bool = False) -> None:
        self.n, self.m, self.N = n, m, N
        self.constrained = constrained
        q = n + m
        self.t = n * (n + 1) // 2  # entries of one P_j
        self.tq = q * (q + 1) // 2  # entries of one LMI block
        self.p_rows, self.p_cols = _triangle(n)
        basis = np.zeros((self.t, n, n))
        for k, (a, b) in enumerate(zip(self.p_rows, self.p_cols, strict=True)):
            basis[k, a, b] = basis[k, b, a] = 1.0
        self.basis = basis  # P = sum_k x_k basis[k]
        lifted = np.zeros((self.t, q, q))
        lifted[:, :n, :n] = basis
        self.lifted = svec(lifted)  # (t, tq): P_j in the top-left block of an LMI
        self.basis_vec = svec(basis)  # (t, t)
        lam_block = np.zeros((m, q, q))
        for k in range(m):
            lam_block[k, n + k, n + k] = -1.0
        self.lam_vec = svec(lam_block)  # (m, tq)
        self.first_lam = (N + 1) * self.t
        self.first_nu = self.first_lam + N * m
        self.beta = self.first_nu + N + 1
        self.first_mu = self.beta + 1
        self.variables = self.first_mu + (N if constrained else 0)
        self.nonneg = N * m + 2 * (N + 1) + (N if constrained else 0)
        self.cones = (
            [clarabel.NonnegativeConeT(self.nonneg)]
            + [clarabel.PSDTriangleConeT(q)] * (2 * N)
            + [clarabel.PSDTriangleConeT(n)] * (N + 1)
        )
        self.rows = self.nonneg + 2 * N * self.tq + (N + 1) * self.t
        self._nonneg_pattern = self._nonneg_entries()
        self._pattern = self._structure()
        # the parts of the data that are the same for every model: no quadratic term, min beta
        self._zero = sps.csc_matrix((self.variables, self.variables))
        self._objective = np.zeros(self.variables)
        self._objective[self.beta] = 1.0

    def _nonneg_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, columns and where each entry of the orthant's rows takes its value from in
        ``[-1, X^2, h U_0^2, h U_1^2, ...]`` (:meth:`data`): 0 (``lam``, ``nu`` and ``beta``),
        1 (``X^2``) or ``2 + k`` (``lam_{i,k}``)."""
        N, m = self.N, self.m
        rows: list[int] = []
        cols: list[int] = []
        source: list[int] = []

        def add(row: int, col: int, where: int) -> None:
            rows.append(row)
            cols.append(col)
            source.append(where)

        for i in range(N * m):  # -lam + s = 0
            add(i, self.first_lam + i, 0)
        for j in range(N + 1):  # -nu + s = 0
            add(N * m + j, self.first_nu + j, 0)
        base = N * m + N + 1
        for j in range(N):  # -beta + sum_{i <= j} h lam_i U^2 + X^2 nu_{j+1} + s = 0
            add(base + j, self.beta, 0)
            for i in range(j + 1):
                for k in range(m):
                    add(base + j, self.first_lam + i * m + k, 2 + k)
            add(base + j, self.first_nu + j + 1, 1)
        add(base + N, self.beta, 0)
        add(base + N, self.first_nu, 1)
        if self.constrained:
            for j in range(N):  # -mu + s = 0
                add(base + N + 1 + j, self.first_mu + j, 0)
        return np.array(rows), np.array(cols), np.array(source)

    def _own(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """``svec([[A'E + E A, E B], [B'E, 0]])`` for every basis matrix E: ``(t, tq)``."""
        n, q = self.n, self.n + self.m
        own = np.zeros((self.t, q, q))
        own[:, :n, :n] = np.transpose(A) @ self.basis + self.basis @ A
        EB = self.basis @ B
        own[:, :n, n:] = EB
        own[:, n:, :n] = np.transpose(EB, (0, 2, 1))
        return svec(own)

    def _structure(self) -> dict[str, Any]:
        """Where the entries of the matrix may be nonzero for *some* model: the pattern of
        dense ``A``, ``B`` and ``P_L``, fixed per shape. Its entries that a model's zeros make
        zero stay in the matrix as explicit zeros, which is what cvxpy hands CLARABEL too;
        measured on the truth plant's storages (n = 9, N = 8), CLARABEL's solves of the
        matrix without them took about 12 % longer, in the same iterations."""
        n, m, N, t, tq = self.n, self.m, self.N, self.t, self.tq
        own = self._own(np.ones((n, n)), np.ones((n, m))) != 0
        rate = self.lifted != 0
        blocks: dict[str, Any] = {}
        # per block (piece j, end e), the entries of P_j's and P_{j+1}'s coefficients
        for name, (at_j, at_next) in (("start", (own | rate, rate)), ("end", (rate, rate | own))):
            blocks[name] = (np.nonzero(at_j), np.nonzero(at_next))
        lam = np.nonzero(self.lam_vec)
        node = np.nonzero(self.basis_vec)
        rows, cols, parts = [], [], []
        r0 = self.nonneg
        for j in range(N):
            for name in ("start", "end"):
                (kj, rj), (kn, rn) = blocks[name]
                rows += [r0 + rj, r0 + rn, r0 + lam[1]]
                cols += [j * t + kj, (j + 1) * t + kn, self.first_lam + j * m + lam[0]]
                if self.constrained:  # mu_j G_j: every entry of the block
                    rows.append(r0 + np.arange(tq))
                    cols.append(np.full(tq, self.first_mu + j))
                parts.append(name)
                r0 += tq
        for j in range(N + 1):  # -(P_j + nu_j PL) + s = -margin I
            rows += [r0 + node[1], r0 + np.arange(t)]
            cols += [j * t + node[0], np.full(t, self.first_nu + j)]
            r0 += t
        return {
            "blocks": blocks,
            "lam": lam,
            "node": node,
            "rows": np.concatenate([self._nonneg_pattern[0], *rows]),
            "cols": np.concatenate([self._nonneg_pattern[1], *cols]),
        }

    def data(
        self,
        A: np.ndarray,
        B: np.ndarray,
        PL: np.ndarray,
        inv_h: float,
        M: np.ndarray,
        hweights: np.ndarray,
        X2: float,
        margin: float,
        forms: np.ndarray | None = None,
    ) -> tuple[sps.csc_matrix, np.ndarray, np.ndarray]:
        """``(A, b, q)`` of CLARABEL for the model ``(A, B)``, Lyapunov weight *PL*, ``1/h``,
        the quadratic form *M*, the weights ``h U^2`` (*hweights*), ``X^2`` and the margin;
        a constrained shape also takes the constraint's *forms* ``G_j`` (``(N, n + m, n + m)``)."""
        if self.constrained != (forms is not None):
            raise ValueError("a constrained shape takes the forms G_j, a plain one none")
        n, N = self.n, self.N
        q = n + self.m
        pattern = self._pattern
        source = self._nonneg_pattern[2]
        orthant = np.concatenate([[-1.0, X2], np.asarray(hweights, float)])[source]
        own = self._own(np.asarray(A, float), np.asarray(B, float))
        rate = inv_h * self.lifted
        coeffs = {"start": (own - rate, rate), "end": (-rate, rate + own)}
        lam = self.lam_vec[pattern["lam"]]
        per_block = {}
        for name, ((kj, rj), (kn, rn)) in pattern["blocks"].items():
            at_j, at_next = coeffs[name]
            per_block[name] = np.concatenate([at_j[kj, rj], at_next[kn, rn], lam])
        node = -self.basis_vec[pattern["node"]]
        nodes = np.concatenate([node, -svec(np.asarray(PL, float))])
        if forms is None:
            pieces = np.concatenate([per_block["start"], per_block["end"]])
            values = np.concatenate([orthant, np.tile(pieces, N), np.tile(nodes, N + 1)])
        else:
            G = svec(np.asarray(forms, float))
            parts = [orthant]
            for j in range(N):
                parts += [per_block["start"], G[j], per_block["end"], G[j]]
            values = np.concatenate([*parts, np.tile(nodes, N + 1)])
        matrix = sps.csc_matrix(
            (values, (pattern["rows"], pattern["cols"])), shape=(self.rows, self.variables)
        )
        block = svec(-margin * np.eye(q) - np.asarray(M, float))
        b = np.concatenate(
            [
                np.zeros(self.nonneg),
                np.tile(block, 2 * N),
                np.tile(svec(-margin * np.eye(n)), N + 1),
            ]
        )
        return matrix, b, self._objective

    def solve(
        self, data: tuple[sps.csc_matrix, np.ndarray, np.ndarray], options: dict[str, Any]
    ) -> Solution:
        """One solve of *data* (:meth:`data`) by a CLARABEL solver built for it alone, on one
        thread (as :func:`workbench.verify.lmi.solve`), with the settings *options*; unpacked."""
        matrix, b, objective = data
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_threads = 1
        for key, value in options.items():
            setattr(settings, key, value)
        sol = clarabel.DefaultSolver(self._zero, objective, matrix, b, self.cones, settings).solve()
        x = np.asarray(sol.x, float)
        n, N, t = self.n, self.N, self.t
        P = np.zeros((N + 1, n, n))
        tri = x[: (N + 1) * t].reshape(N + 1, t)
        P[:, self.p_rows, self.p_cols] = tri
        P[:, self.p_cols, self.p_rows] = tri
        lam = x[self.first_lam : self.first_nu].reshape(N, self.m)
        nu = x[self.first_nu : self.beta].copy()
        mu = x[self.first_mu : self.first_mu + N].copy() if self.constrained else None
        return Solution(str(sol.status), P, lam, nu, int(sol.iterations), mu)
