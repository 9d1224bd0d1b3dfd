r"""Validated l1 norms of an impulse response over the windows of ``[0, T]`` (the *chunks* of
the windowed certificates), from the partition of :mod:`~workbench.worstcase.validated.l1`.

:func:`l1_chunks` bounds :math:`\int_{t_m}^{t_{m+1}} |C e^{At} B| dt` for every window of
:math:`[0, T]` from the one partition that the channel's norm
(:func:`~workbench.worstcase.validated.l1.l1_upper`) uses, cut again at the window ends.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from flint import arb

from workbench.worstcase.validated.enclosures import (
    PRECISION,
    Response,
    float_up,
    working_precision,
)
from workbench.worstcase.validated.l1 import L1Bound, _non_finite, _partition, _shaped
from workbench.worstcase.validated.modal import ModalResponse

__all__ = ["l1_chunks"]

Piece = tuple[float, float, int, arb | None]


def l1_chunks(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: float = 0.0,
    *,
    horizon: float,
    windows: int,
    max_pieces: int = 200_000,
) -> list[float] | str:
    r"""Proven upper bounds of the chunks :math:`\int_{t_m}^{t_{m+1}} |C e^{At} B| dt`
    (plus :math:`|D|` for the first), :math:`t_m = mT/W`, from one partition of
    :math:`[0, T]`; or the reason there are none.

    The partition of :func:`~workbench.worstcase.validated.l1.l1_upper` is cut again at both
    floats next to every :math:`t_m` (below and above; one float when :math:`t_m` is one). A
    proven sign or enclosure of a piece holds on its parts, so each part's contribution is
    bounded as in :func:`~workbench.worstcase.validated.l1.l1_upper` (a signed run's
    :math:`|F(b) - F(a)|`, an unsigned part's width times its piece's :math:`\sup|h|`). Chunk
    *m* sums the parts inside :math:`[\mathrm{down}(t_m), \mathrm{up}(t_{m+1})]`, which
    contains the exact window (the one-float slivers around an inexact :math:`t_m` count in
    both chunks). One pass replaces the :math:`W` norms on :math:`[0, t_m]` that the
    differences of :func:`~workbench.worstcase.validated.l1.l1_upper` need.
    """
    A, B, C = _shaped(A, B, C)
    if not (math.isfinite(horizon) and horizon > 0) or windows < 1:
        return f"horizon must be > 0 and windows >= 1, got {horizon}, {windows}"
    bad = _non_finite(A, B, C, float(D))
    if bad is not None:
        return bad
    h = Fraction(horizon) / windows
    downs, ups = [0.0], [0.0]
    for m in range(1, windows + 1):
        t = h * m
        f = float(t)
        downs.append(f if Fraction(f) <= t else math.nextafter(f, -math.inf))
        ups.append(f if Fraction(f) >= t else math.nextafter(f, math.inf))
    ups[-1] = downs[-1] = float(horizon)
    part = _partition(A, B, C, horizon=float(horizon), max_pieces=max_pieces)
    if isinstance(part, L1Bound):
        return part.reason or "not certified"
    if part.resp is None:  # the exact reduction leaves no state
        return [abs(float(D))] + [0.0] * (windows - 1)
    with working_precision(PRECISION):
        pieces = _split(part.pieces, sorted({*downs, *ups}))
        return _chunked(part.resp, pieces, downs, ups, float(D))


def _split(pieces: list[Piece], cuts: list[float]) -> list[Piece]:
    """*pieces* cut at every point of *cuts* inside one: a proven sign and an enclosure of
    ``h`` over a piece hold on each part of it."""
    out: list[Piece] = []
    for lo, hi, s, enc in pieces:
        inner = [c for c in cuts if lo < c < hi]
        ends = [lo, *inner, hi]
        out.extend((a, b, s, enc) for a, b in zip(ends, ends[1:], strict=False))
    return out


def _chunked(
    resp: Response | ModalResponse,
    pieces: list[Piece],
    downs: list[float],
    ups: list[float],
    D: float,
) -> list[float] | str:
    """The chunk sums of :func:`l1_chunks` over pieces that no cut point crosses, rounded up
    (or why not)."""
    W = len(downs) - 1
    chunks = [arb(0) for _ in range(W)]
    cuts = {*downs, *ups}

    def add(lo: float, hi: float, value: arb) -> None:
        for m in range(W):
            if downs[m] <= lo and hi <= ups[m + 1]:
                chunks[m] += value

    k = 0
    while k < len(pieces):
        lo, hi, s, enc = pieces[k]
        if s == 0:
            sup = resp.enclose(lo, hi) if enc is None else enc
            add(lo, hi, (arb(hi) - arb(lo)) * sup.abs_upper())
            k += 1
            continue
        start = lo
        while True:  # a signed run, closed at the next cut point
            end = pieces[k][1]
            at_cut = end in cuts
            k += 1
            if at_cut or k >= len(pieces) or pieces[k][2] != s:
                break
        add(start, end, abs(resp.primitive(end) - resp.primitive(start)).abs_upper())
    chunks[0] += abs(arb(D))
    if not all(c.is_finite() for c in chunks):
        return "ball arithmetic overflowed"
    return [float_up(c) for c in chunks]
