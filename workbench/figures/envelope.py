"""Dense traces thinned for drawing, keeping their min/max envelope (no peak is lost).

A 40 s response at 1 kHz has 40 000 samples, far more than the few hundred pixel columns a
panel spans. :func:`envelope` cuts the trace into ``buckets`` runs of consecutive samples and
keeps, from each, its smallest and its largest sample in their time order, so the drawn line
reaches every local extreme the full trace reaches at that resolution and the exact
``max |y|`` of the original. Traces already short enough are returned unchanged.
"""

from __future__ import annotations

import numpy as np

#: Runs per trace: about two per pixel column of a report panel at desktop and phone widths.
BUCKETS = 1500


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` reduced to at most ``2 * buckets`` samples, extremes of each run kept.

    Parameters
    ----------
    t, y : numpy.ndarray
        Sample times and values (same length; NaN values are kept where they are extremes).
    buckets : int
        Number of runs of consecutive samples.

    Returns
    -------
    t, y : numpy.ndarray
        The samples kept, in time order (a subset of the input samples).
    """
    t = np.asarray(t, float).ravel()
    y = np.asarray(y, float).ravel()
    if t.size != y.size:
        raise ValueError(f"t and y must have the same length, got {t.size} and {y.size}")
    if y.size <= 2 * buckets or buckets < 1:
        return t, y
    edges = np.linspace(0, y.size, buckets + 1).astype(int)
    owner = np.repeat(np.arange(buckets), np.diff(edges))  # the run of each sample
    keep = np.zeros(y.size, bool)
    for pick in (np.minimum, np.maximum):
        extreme = pick.reduceat(y, edges[:-1])
        hits = np.flatnonzero(y == extreme[owner])  # every sample equal to its run's extreme
        first = hits[np.r_[True, owner[hits][1:] != owner[hits][:-1]]]  # first per run
        keep[first] = True
    return t[keep], y[keep]
