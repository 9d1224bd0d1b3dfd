"""The choice of the loop-transformation factor ``c`` of the single fixed point (``mrac_smc``).

The float peak of the single fixed point varies smoothly with ``c`` where it closes, and its
quick scan (:func:`~workbench.worstcase.certify.adaptive.search.float_search`) tries a coarse
grid. Two refinements choose further ``c`` from what the grid gave: the vertex of a parabola
through the best points (:func:`parabola_vertex`), and, where no ``c`` of the grid closes, a
descent below it (:func:`below_grid`). Both only propose ``c``; the search scans them like the
grid's, and only the chosen one is re-checked.
"""

from __future__ import annotations

from collections.abc import Callable

#: The quick scan adds the vertex of the parabola through its best ``c`` and the two nearest
#: (:func:`parabola_vertex`) when that vertex lies this far from every ``c`` scanned, at least ...
VERTEX_SPACING = 0.02
#: ... and the parabola predicts a peak this much (relative) below the best one scanned.
VERTEX_GAIN = 5e-3


def parabola_vertex(points: list[tuple[float, float]]) -> float | None:
    """Where the parabola through the scan's best ``(c, peak)`` and its two nearest neighbours
    in ``c`` has its minimum, rounded to 1e-3; None unless that is a real refinement.

    The float peak of the single fixed point varies smoothly with ``c``, and a coarse grid can
    miss its minimum by far: on the three-mode truth plant the grid's best is 0.04925 at
    c = 0.5, the vertex through c = 0.5, 0.8, 0.9 is 0.646, and its peak 0.04468. The vertex must
    lie between the three points (no extrapolation), be convex, stay :data:`VERTEX_SPACING` away
    from every scanned ``c`` and promise a gain of :data:`VERTEX_GAIN`; the search itself then
    decides (the new ``c`` is one more scan entry, kept only if it is the best).
    """
    pts = sorted({float(c): float(y) for c, y in points}.items())
    if len(pts) < 3:
        return None
    i = min(range(len(pts)), key=lambda j: pts[j][1])
    lo = min(max(i - 1, 0), len(pts) - 3)
    (c0, y0), (c1, y1), (c2, y2) = pts[lo : lo + 3]
    d01, d12 = (y1 - y0) / (c1 - c0), (y2 - y1) / (c2 - c1)
    curvature = (d12 - d01) / (c2 - c0)
    if not curvature > 0:
        return None
    vertex = 0.5 * (c0 + c1) - d01 / (2.0 * curvature)
    predicted = y0 + d01 * (vertex - c0) + curvature * (vertex - c0) * (vertex - c1)
    vertex = round(vertex, 3)
    if not c0 <= vertex <= c2 or min(abs(vertex - c) for c, _ in pts) < VERTEX_SPACING:
        return None
    return vertex if predicted < (1.0 - VERTEX_GAIN) * pts[i][1] else None


#: The smaller ``c`` tried, largest first, where no ``c`` of the grid closes (:func:`below_grid`).
FALLBACK_C = (0.4, 0.3, 0.2, 0.1)
#: Halvings of the gap between the first of them that closes and the one above it.
FALLBACK_HALVINGS = 2


def below_grid(try_c: Callable[[float], bool], lowest: float) -> None:
    """Where no ``c`` of the grid closes: try :data:`FALLBACK_C` below *lowest*, largest first,
    until one closes, then halve the gap to the ``c`` above it :data:`FALLBACK_HALVINGS` times,
    moving up where the middle closes and down where it does not.

    *try_c(c)* scans one ``c`` and tells whether it closed. On strongly sliding designs
    (``eta a`` of 3 to 4) the single fixed point diverges for every ``c >= 0.5`` and closes in a
    band below, tightest at the band's top: four of the coverage benchmark's five uncertified
    designs close there (one at 0.2357 with c = 0.15 and 0.1275 with 0.3, diverging at 0.35).
    Loose, but a certificate where there was none.
    """
    above = lowest
    for c in (c for c in FALLBACK_C if c < lowest):
        if not try_c(c):
            above = c
            continue
        low = c
        for _ in range(FALLBACK_HALVINGS):
            mid = round(0.5 * (low + above), 4)
            if try_c(mid):
                low = mid
            else:
                above = mid
        return
