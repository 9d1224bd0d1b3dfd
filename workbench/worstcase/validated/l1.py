r"""Validated (ball-arithmetic) l1 norms of linear impulse responses over a finite horizon.

For :math:`h(t) = C e^{A t} B` the function :func:`l1_upper` encloses

.. math::

    \|h\|_{1,[0,T]} + |D| = \int_0^T |C e^{A t} B|\, dt + |D|

between two floats that are proven bounds, computed with arb balls (python-flint). Every float
of ``A, B, C, D`` is taken as the exact rational number it represents.

The argument, step by step:

1. *Exact reduction.* States that ``B`` cannot reach or that cannot reach ``C`` in the
   sparsity graph of ``A`` are removed; the impulse response is unchanged (unreachable states
   stay zero, unobserved states never feed the observed ones).
2. *Partition.* The zero crossings of ``h`` are located in floating point (a fine grid, then
   Newton steps). They only place the cuts: nothing below depends on their accuracy.
3. *Sign proofs.* On each piece ``[a, b]`` between crossings, ``h`` is enclosed by a Taylor
   model around the midpoint :math:`m`,
   :math:`h(m + \tau) \in \sum_{k < K} C A^k v_m \tau^k / k! + R_K`,
   :math:`v_m = e^{A m} B` enclosed by :class:`~workbench.worstcase.validated.enclosures.Flow`
   (ball exponentials at the powers of two of a fine dyadic grid, then a short Taylor series with
   a proven remainder to the point),
   :math:`|R_K| \le \|C A^K\|_1 e^{\|A\|_\infty r} \|v_m\|_\infty r^K / K!`, :math:`r = (b-a)/2`.
   Where the eigenvalues of ``A`` are simple (a certified ball diagonalisation), the same
   Taylor model comes from :math:`h = \sum_i g_i e^{\lambda_i t}` instead
   (:mod:`~workbench.worstcase.validated.modal`): ``n`` exponentials per point instead of a
   chain of ball matrix products, the point values and the primitive of step 4 likewise.
   A piece has a proven constant sign when that enclosure excludes 0, or when the enclosure of
   :math:`h'` excludes 0 and the point values :math:`h(a), h(b)` have the same proven sign.
   Pieces that fail are bisected; below a minimum width, or once their whole contribution is
   negligible (:func:`negligible_size`), they are kept as *unsigned* pieces.
4. *Integrals.* Over a run of signed pieces :math:`\int_a^b |h| = |F(b) - F(a)|` exactly, with
   :math:`F(t) = C \Psi(t) B`, :math:`\Psi(t) = \int_0^t e^{As} ds`, the last entry of the
   flow of the augmented system :math:`\dot x = A x, \dot F = C x` from :math:`(B, 0)`.
   Unsigned pieces (tiny intervals around the crossings, stretches of a decayed tail) add at
   most width times :math:`\sup |h|` to the upper bound and nothing to the lower one.

The upper bound is rounded upward to a float, the lower one downward. The result depends on the
floats of ``A, B, C, D`` and the horizon alone, so :func:`l1_upper` keeps the last
:data:`MEMO_SIZE` results and answers an exactly repeated call from them.

*Shared work.* The channels of one model repeat much of this: the same reduced state matrix
and input column give the same flow :math:`e^{At}B`, the same state matrix the same ball
exponentials, eigen-decomposition and balancing, and a channel's norm and its chunks
(:func:`~workbench.worstcase.validated.chunks.l1_chunks`, at any number of windows) the same
partition. Each of these is kept per process by the exact floats it is a function of
(:data:`_PARTITIONS`, :data:`~workbench.worstcase.validated.enclosures._FLOWS`, ...), so a
channel computed after others gets, ball for ball, what it would compute alone: sharing changes
the time, never a bound. :func:`forget_kept` empties them.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg as sla
from flint import arb

from workbench.runtime.lru import kept
from workbench.worstcase.validated.enclosures import (
    PRECISION,
    TAYLOR_ORDER,
    Response,
    ball_sign,
    float_down,
    float_up,
    working_precision,
)
from workbench.worstcase.validated.float_side import (
    balance,
    float_crossings,
    l1_float,
    reduce_structurally,
)
from workbench.worstcase.validated.modal import ModalResponse, modal_response

__all__ = [
    "PRECISION",
    "TAYLOR_ORDER",
    "L1Bound",
    "balance",
    "float_crossings",
    "float_down",
    "float_up",
    "l1_float",
    "l1_upper",
    "l1_upper_channels",
    "negligible_size",
    "reduce_structurally",
    "forget_kept",
]

#: Norms kept by :func:`l1_upper` for exactly repeated data (the certificates of one loop at
#: several ``dbar``, or channels that coincide): the result is a function of the floats alone.
MEMO_SIZE = 256
NEGLIGIBLE = 1e-15  # share of T max|h| below which a piece is not worth a sign proof
_MEMO: OrderedDict[tuple[Any, ...], L1Bound] = OrderedDict()


@dataclass(frozen=True)
class L1Bound:
    """A proven enclosure of :math:`\\int_0^T |C e^{At} B| dt + |D|`.

    Attributes
    ----------
    upper, lower : float or None
        Proven upper and lower bounds (rounded outward); ``None`` when not certified.
    certified : bool
        True when both bounds were proven in ball arithmetic.
    reason : str or None
        Why the bound is not certified.
    intervals : int
        Number of pieces the horizon was cut into (signed and unsigned).
    details : dict
        ``states`` (kept after the exact reduction), ``signed`` and ``unsigned`` piece counts,
        ``unsigned_width`` (total width of the unsigned pieces, s), ``crossings``.
    """

    upper: float | None
    lower: float | None
    certified: bool
    reason: str | None = None
    intervals: int = 0
    details: dict[str, Any] = field(default_factory=dict)


def forget_kept() -> None:
    """Empty every per-process store of the validated l1 norms: the results
    (:data:`_MEMO`), the partitions (:data:`_PARTITIONS`), the shared state flows and ball
    exponentials (:mod:`~workbench.worstcase.validated.enclosures`), the ball diagonalisations
    (:mod:`~workbench.worstcase.validated.modal`) and the float side's
    decompositions. Each holds a function of its key's floats alone, so only time changes."""
    from workbench.worstcase.validated import enclosures, float_side, modal

    _MEMO.clear()
    modal._DIAGONALS.clear()
    _PARTITIONS.clear()
    _grid_states.cache_clear()
    enclosures._FLOWS.clear()
    enclosures._POWERS.clear()
    for cached in (float_side._eigen, float_side._grid_exponentials, float_side._balancing):
        cached.cache_clear()


def negligible_size(A: np.ndarray, B: np.ndarray, C: np.ndarray, horizon: float) -> float:
    """A piece's contribution (width times the bound on ``|h|``) below which no sign is proven.

    :data:`NEGLIGIBLE` times ``T`` times the largest ``|C e^{At} B|`` on a float grid. The
    piece then counts as unsigned, its whole contribution added to the upper bound, so the
    bound stays proven and grows by less than ``max_pieces`` times this size; only the work
    depends on the float grid. It spares the sign proofs in a decayed tail, where ``|h|`` is
    far below the enclosures' radius and the pieces would otherwise shrink to rounding widths.
    """
    c = C.ravel()
    states = _grid_states(A.shape, A.tobytes(), B.tobytes(), float(horizon))
    top = float(max(map(abs, map(c.dot, states))))  # the first largest |c v|, row by row
    return NEGLIGIBLE * top * horizon if math.isfinite(top) else 0.0


@lru_cache(maxsize=32)
def _grid_states(shape: tuple[int, ...], a: bytes, b: bytes, horizon: float) -> np.ndarray:
    """The float states ``B, ad B, ad^2 B, ...`` (513 rows), ``ad = expm(A T / 512)``, of
    :func:`negligible_size`: kept by the floats of ``A, B`` and ``T``, so every output of one
    input column reads the same rows (read-only)."""
    steps = 512
    A = np.frombuffer(a, float).reshape(shape)
    ad = sla.expm(A * (horizon / steps))
    out = np.empty((steps + 1, shape[0]))
    v = np.frombuffer(b, float).copy()
    out[0] = v
    for j in range(steps):
        v = ad @ v
        out[j + 1] = v
    out.setflags(write=False)
    return out


def _pieces(
    resp: Response | ModalResponse,
    a: float,
    b: float,
    min_width: float,
    budget: list[int],
    negligible: float = 0.0,
) -> list[tuple[float, float, int, arb]]:
    """Cut ``[a, b]`` into pieces ``(a, b, sign, enclosure)``; sign 0 marks an unsigned piece.

    A piece is cut until its sign is proven, it is narrower than *min_width*, the *budget* is
    spent, or its contribution ``(b - a) sup|h|`` is at most *negligible*
    (:func:`negligible_size`).
    """
    out: list[tuple[float, float, int, arb]] = []
    stack = [(a, b)]
    while stack:
        lo, hi = stack.pop()
        budget[0] -= 1
        enc = resp.enclose(lo, hi)
        s = ball_sign(enc)
        if s == 0:
            s_lo, s_hi = ball_sign(resp.value(lo)), ball_sign(resp.value(hi))
            if s_lo != 0 and s_lo == s_hi and ball_sign(resp.enclose(lo, hi, order=1)) != 0:
                s = s_lo
        small = s == 0 and (hi - lo) * float(enc.abs_upper()) <= negligible
        if s != 0 or small or hi - lo <= min_width or budget[0] <= 0:
            out.append((lo, hi, s, enc))
            continue
        mid = 0.5 * (lo + hi)
        stack.append((mid, hi))
        stack.append((lo, mid))
    return out


def _shaped(A: Any, B: Any, C: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Single-input, single-output data as float arrays ``n x n``, ``n x 1`` and ``1 x n``."""
    A = np.atleast_2d(np.asarray(A, float))
    return A, np.asarray(B, float).reshape(-1, 1), np.asarray(C, float).reshape(1, -1)


def _non_finite(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float) -> str | None:
    """Why the data cannot be bounded (a non-finite entry), or None."""
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        return "A, B or C has a non-finite entry"
    if not math.isfinite(D):
        return "D is not finite"
    return None


def l1_upper(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    horizon: float,
    max_pieces: int = 200_000,
) -> L1Bound:
    """Proven bounds of :math:`\\int_0^T |C e^{At} B| dt + |D|` (single input, single output).

    Parameters
    ----------
    A, B, C : numpy.ndarray
        ``n x n``, ``n x 1`` (or length n) and ``1 x n`` (or length n) state-space data.
    D : float
        Feed-through.
    horizon : float
        ``T`` in seconds (> 0).
    max_pieces : int
        Work limit; beyond it the bound is returned uncertified.

    Returns
    -------
    L1Bound
        ``upper`` (rounded up) and ``lower`` (rounded down), both proven, or ``None`` with a
        reason.
    """
    A, B, C = _shaped(A, B, C)
    D = float(D)
    if not (math.isfinite(horizon) and horizon > 0):
        return L1Bound(None, None, False, f"horizon must be a finite number > 0, got {horizon}")
    bad = _non_finite(A, B, C, D)
    if bad is not None:
        return L1Bound(None, None, False, bad)
    got = kept(
        _MEMO,
        (*_key(A, B, C, float(horizon), max_pieces), D),
        lambda: _l1_upper(A, B, C, D, horizon=float(horizon), max_pieces=max_pieces),
        MEMO_SIZE,
    )
    return replace(got, details=dict(got.details))


@dataclass(frozen=True)
class _Partition:
    """The proven pieces of one channel's ``[0, T]`` (the signs and enclosures of
    :func:`_pieces`, the unsigned intervals around the crossings) with the ball data that
    proved them: what :func:`_l1_upper` sums, for any feed-through, and
    :func:`~workbench.worstcase.validated.chunks.l1_chunks` for any window ends."""

    resp: Response | ModalResponse | None  # None when the exact reduction leaves no state
    pieces: list[tuple[float, float, int, arb | None]]
    states: int
    crossings: int


#: Partitions kept per process by the channel's floats, horizon and work limit, most recently
#: used last: a channel's norm (:func:`l1_upper`) and its chunks for every number of windows
#: (:func:`~workbench.worstcase.validated.chunks.l1_chunks`) come from one partition, as each
#: did alone.
PARTITIONS_KEPT = 32
_PARTITIONS: OrderedDict[tuple[Any, ...], _Partition | L1Bound] = OrderedDict()


def _partition(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, *, horizon: float, max_pieces: int
) -> _Partition | L1Bound:
    """The partition of checked float data (kept in :data:`_PARTITIONS`), or the failed
    :class:`L1Bound` when it needs more than *max_pieces* pieces."""
    return kept(
        _PARTITIONS,
        _key(A, B, C, float(horizon), max_pieces),
        lambda: _cut(A, B, C, horizon=horizon, max_pieces=max_pieces),
        PARTITIONS_KEPT,
    )


def _key(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, horizon: float, max_pieces: int
) -> tuple[Any, ...]:
    """Everything a partition depends on: the channel's floats, the horizon, the work limit
    and the settings of the enclosures (the norm's memo adds the feed-through)."""
    return (
        A.shape,
        A.tobytes(),
        B.tobytes(),
        C.tobytes(),
        horizon,
        max_pieces,
        PRECISION,
        TAYLOR_ORDER,
        NEGLIGIBLE,
    )


def _cut(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, *, horizon: float, max_pieces: int
) -> _Partition | L1Bound:
    """:func:`_partition`, computed: steps 1 to 3 of the module docstring."""
    A, B, C = balance(*reduce_structurally(A, B, C))
    n = A.shape[0]
    if n == 0:
        return _Partition(None, [], 0, 0)
    cross = [t for t in float_crossings(A, B, C, horizon=horizon) if 0 < t < horizon]
    with working_precision(PRECISION):
        resp = modal_response(A, B, C) or Response(A, B, C, horizon)
        spacing = horizon / max(1, len(cross) + 1)
        # a short unsigned interval around every crossing (and t = 0), wide enough for the
        # values at its ends to have proven signs
        cuts: list[tuple[float, float]] = []
        for t in [0.0, *cross]:
            if t == 0.0 and ball_sign(resp.value(0.0)) != 0:
                continue  # h(0) != 0: no crossing at the start
            delta = 1e-10 * max(1.0, horizon)
            while delta < 1e-3 * spacing:
                lo, hi = max(0.0, t - delta), min(horizon, t + delta)
                if (lo == 0.0 or ball_sign(resp.value(lo)) != 0) and ball_sign(resp.value(hi)) != 0:
                    break
                delta *= 10
            cuts.append((max(0.0, t - delta), min(horizon, t + delta)))
        merged: list[tuple[float, float]] = []
        for lo, hi in cuts:
            if merged and lo <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
            else:
                merged.append((lo, hi))
        min_width = 1e-13 * horizon
        negligible = negligible_size(A, B, C, horizon)
        budget = [max_pieces]
        pieces: list[tuple[float, float, int, arb | None]] = []
        if not merged or merged[0][0] > 0.0:
            first = merged[0][0] if merged else horizon
            pieces.extend(_pieces(resp, 0.0, first, min_width, budget, negligible))
        for j, (lo, hi) in enumerate(merged):
            pieces.append((lo, hi, 0, None))
            nxt = merged[j + 1][0] if j + 1 < len(merged) else horizon
            if nxt > hi:
                pieces.extend(_pieces(resp, hi, nxt, min_width, budget, negligible))
    if budget[0] <= 0:
        return L1Bound(None, None, False, f"more than {max_pieces} pieces needed", len(pieces), {})
    return _Partition(resp, pieces, n, len(cross))


def _l1_upper(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float,
    *,
    horizon: float,
    max_pieces: int,
) -> L1Bound:
    """:func:`l1_upper` of checked float data (the sums not memoised, the partition kept by
    :func:`_partition`)."""
    part = _partition(A, B, C, horizon=horizon, max_pieces=max_pieces)
    if isinstance(part, L1Bound):
        return replace(part, details=dict(part.details))
    n, resp, pieces = part.states, part.resp, part.pieces
    if resp is None:
        return L1Bound(abs(D), abs(D), True, None, 0, {"states": 0})
    with working_precision(PRECISION):
        upper, lower = arb(0), arb(0)
        unsigned_width = 0.0
        signed = unsigned = 0
        k = 0
        while k < len(pieces):
            lo, hi, s, enc = pieces[k]
            if s == 0:
                sup = resp.enclose(lo, hi) if enc is None else enc
                width = arb(hi) - arb(lo)
                upper += width * sup.abs_upper()
                unsigned_width += hi - lo
                unsigned += 1
                k += 1
                continue
            end = k
            while end + 1 < len(pieces) and pieces[end + 1][2] == s:
                end += 1
            integral = abs(resp.primitive(pieces[end][1]) - resp.primitive(lo))
            upper += integral.abs_upper()
            lower += integral.abs_lower()
            signed += end - k + 1
            k = end + 1
        upper += abs(arb(D))
        lower += abs(arb(D))
        if not (upper.is_finite() and lower.is_finite()):
            return L1Bound(None, None, False, "ball arithmetic overflowed", len(pieces), {})
        return L1Bound(
            upper=float_up(upper),
            lower=max(0.0, float_down(lower)),
            certified=True,
            reason=None,
            intervals=len(pieces),
            details={
                "states": n,
                "signed": signed,
                "unsigned": unsigned,
                "unsigned_width": unsigned_width,
                "crossings": part.crossings,
            },
        )


def l1_upper_channels(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None, *, horizon: float
) -> list[list[L1Bound]]:
    """:func:`l1_upper` of every output-input pair: ``result[i][j]`` for output i, input j."""
    B = np.asarray(B, float)
    C = np.atleast_2d(np.asarray(C, float))
    B = B.reshape(-1, 1) if B.ndim == 1 else B
    Dm = np.zeros((C.shape[0], B.shape[1])) if D is None else np.atleast_2d(np.asarray(D, float))
    return [
        [l1_upper(A, B[:, j], C[i], float(Dm[i, j]), horizon=horizon) for j in range(B.shape[1])]
        for i in range(C.shape[0])
    ]
