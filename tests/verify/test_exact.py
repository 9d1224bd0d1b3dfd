"""The flint-based definiteness verdict against matrices of known inertia and the Fractions path.

Independent reference: a congruence :math:`S D S^T` (S invertible, rational) has the inertia of
the diagonal D (Sylvester's law of inertia), so its verdict is known before any elimination.
Second reference: the symmetric elimination on :class:`fractions.Fraction` rows, the check the
flint path replaces; both must agree on every matrix, including singular ones and ones whose
leading minors vanish (where flint's fraction-free LU exchanges rows).
"""

from __future__ import annotations

import random
from fractions import Fraction

import numpy as np
import pytest
from flint import fmpq, fmpq_mat, fmpz

from workbench.verify.exact import _eliminate, definiteness, qmat, qnum, rationals, sym


def _known(diag: list[Fraction]) -> str:
    if any(v < 0 for v in diag):
        return "indefinite"
    return "psd" if any(v == 0 for v in diag) else "pd"


def _congruent(rng: random.Random, diag: list[Fraction], permute: bool) -> list[list[Fraction]]:
    """S D S^T with S = (unit lower triangular) times an optional permutation: invertible."""
    n = len(diag)
    L = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        L[i][i] = Fraction(1)
        for j in range(i):
            L[i][j] = Fraction(rng.randint(-9, 9), rng.randint(1, 7))
    order = list(range(n))
    if permute:
        rng.shuffle(order)
    S = [L[order[i]] for i in range(n)]
    return [
        [sum((S[i][k] * diag[k] * S[j][k] for k in range(n)), Fraction(0)) for j in range(n)]
        for i in range(n)
    ]


def _fractions_verdict(M: list[list[Fraction]]) -> str:
    return _eliminate([row[:] for row in M])


@pytest.mark.parametrize("seed", range(300))
def test_known_inertia_and_fractions_agree(seed: int) -> None:
    rng = random.Random(seed)
    n = rng.randint(1, 9)
    kind = seed % 3  # pd, psd (singular), indefinite
    diag = [Fraction(rng.randint(1, 50), rng.randint(1, 9)) for _ in range(n)]
    if kind == 1:
        for k in rng.sample(range(n), rng.randint(1, n)):
            diag[k] = Fraction(0)
    elif kind == 2:
        diag[rng.randrange(n)] = -Fraction(rng.randint(1, 50), rng.randint(1, 9))
    M = _congruent(rng, diag, permute=seed % 2 == 0)
    expected = _known(diag)
    assert _fractions_verdict(M) == expected
    assert definiteness(M) == expected
    assert definiteness(qmat(M)) == expected
    assert definiteness(np.array(M, dtype=object)) == expected


EDGE = [
    ([], "pd"),
    ([[0]], "psd"),
    ([[-1]], "indefinite"),
    ([[Fraction(1, 3)]], "pd"),
    ([[0, 0], [0, 0]], "psd"),
    ([[0, 1], [1, 0]], "indefinite"),
    ([[0, 0], [0, 1]], "psd"),
    ([[1, 0], [0, 0]], "psd"),
    ([[0, 0], [0, -1]], "indefinite"),
    ([[1, 0, 0], [0, 0, 0], [0, 0, 1]], "psd"),  # a zero leading minor: fflu exchanges rows
    ([[1, 1, 1], [1, 1, 1], [1, 1, 1]], "psd"),
    ([[1, 2], [2, 4]], "psd"),
    ([[1, 2], [2, 3]], "indefinite"),
    ([[2, -1, 0], [-1, 2, -1], [0, -1, 2]], "pd"),
    ([[5e-324, 0.0], [0.0, 1e300]], "pd"),  # the smallest subnormal and a huge float, exactly
    ([[1e-300, 1e-150], [1e-150, 1e-300]], "indefinite"),  # det < 0 exactly
    ([[1.0, 1.0], [1.0, 1.0 + 2.0**-52]], "pd"),  # det = 2^-52 > 0 exactly
    ([[1.0, 1.0], [1.0, 1.0 - 2.0**-53]], "indefinite"),
]


@pytest.mark.parametrize(("rows", "expected"), EDGE)
def test_edge_cases(rows: list[list[float]], expected: str) -> None:
    exact = [[Fraction(v) for v in row] for row in rows]
    assert _fractions_verdict(exact) == expected
    assert definiteness(exact) == expected
    assert definiteness(rows) == expected  # floats and ints taken exactly
    if rows:
        assert definiteness(np.array(rows, dtype=float)) == expected


@pytest.mark.parametrize("seed", range(40))
def test_random_float_matrices_match_fractions(seed: int) -> None:
    """Solver-like float data near the boundary: P - s I with s around lambda_min(P)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    G = rng.normal(size=(n, n))
    P = G @ G.T
    lo = float(np.linalg.eigvalsh(P)[0])
    M = P - lo * (1 + rng.uniform(-1e-9, 1e-9)) * np.eye(n)
    M = 0.5 * (M + M.T)
    assert definiteness(M) == _fractions_verdict(rationals(M))


def test_conversions_are_exact() -> None:
    assert qnum(0.1) == fmpq(*(0.1).as_integer_ratio())
    assert qnum(Fraction(2, 6)) == fmpq(1, 3)
    assert qnum(np.int64(-7)) == fmpq(-7)
    assert qnum(10**40) == fmpq(10**40)
    assert qnum(fmpz(3) ** 80) == fmpq(3**80)  # not through a float
    q = qmat(np.array([0.5, 0.25]))
    assert (q.nrows(), q.ncols()) == (2, 1)
    assert sym(fmpq_mat(2, 2, [1, 2, 0, 1])) == fmpq_mat(2, 2, [1, 1, 1, 1])
    with pytest.raises((ValueError, OverflowError)):
        qnum(float("nan"))
