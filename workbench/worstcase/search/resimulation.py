r"""CVODES re-simulation of a piecewise-constant disturbance, restarted only where it jumps.

A signal on a grid of step :math:`\Delta` is split into runs of equal cell values. Each run of
:math:`L` cells is integrated by one CVODES call from its start with outputs at its
:math:`L` cell ends (CVODES interpolates between its own steps), so the adaptive integrator is
restarted once per jump of the signal rather than once per cell: a bang-bang signal on a fine grid
(tens of thousands of cells, a thousand switches) costs about as much as on a coarse one. The
integrators are built once per run length and reused.

Runs longer than :data:`CHUNK_S` are integrated a chunk at a time, and the integration stops
once the state leaves :data:`DIVERGED` (or CVODES fails): an unstable loop's response then reads
``inf`` from there on instead of CVODES crawling towards overflow.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

CHUNK_S = 0.25  # s, longest single CVODES call
DIVERGED = 1e12  # |x| beyond this counts as diverged (CVODES at rtol 1e-12 stalls near 1e23)


def runs(d: np.ndarray) -> list[tuple[int, int, float]]:
    """``(first_cell, length, value)`` of each maximal run of equal values of *d*."""
    d = np.asarray(d, float).ravel()
    if d.size == 0:
        return []
    edges = np.flatnonzero(d[1:] != d[:-1]) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [d.size]])
    return [(int(a), int(b - a), float(d[a])) for a, b in zip(starts, stops, strict=True)]


def cvodes_cells(
    loop: Any, d: np.ndarray, *, grid: float, rtol: float = 1e-12, atol: float = 1e-14
) -> tuple[np.ndarray, np.ndarray]:
    """States and outputs at every cell end under cell values *d* (control on, ``r = 0``).

    Parameters
    ----------
    loop : ClosedLoop
        Anything with ``rhs`` (inputs ``x, d, r, on``; outputs ``xdot, y, ...``), ``x0`` and
        ``n_states``.
    d : numpy.ndarray
        Cell values, held over ``[j grid, (j + 1) grid)``.
    grid : float
        Cell length (s).
    rtol, atol : float
        CVODES tolerances (the defaults of :func:`workbench.sim.integrators.cvodes_simulator`).

    Returns
    -------
    x : numpy.ndarray
        ``nx x n_cells``, the state at each cell end.
    y : numpy.ndarray
        ``n_cells``, the output there with that cell's input (left limit).
    """
    d = np.asarray(d, float).ravel()
    n = int(loop.rhs.size1_in(0))
    xs = ca.MX.sym("x", n)
    p = ca.MX.sym("p", 3)
    dae = {"x": xs, "p": p, "ode": loop.rhs(xs, p[0], p[1], p[2])[0]}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 100000}
    made: dict[int, ca.Function] = {}
    x = np.full((n, d.size), np.inf)
    state = np.asarray(loop.x0, float).ravel()
    chunk = max(1, int(round(CHUNK_S / grid)))
    pieces = [
        (first + k, min(chunk, length - k), value)
        for first, length, value in runs(d)
        for k in range(0, length, chunk)
    ]
    for first, length, value in pieces:
        if length not in made:
            times = [grid * (k + 1) for k in range(length)]
            made[length] = ca.integrator(f"cv_run_{length}", "cvodes", dae, 0.0, times, opts)
        try:
            out = np.array(made[length](x0=state, p=[value, 0.0, 1.0])["xf"]).reshape(n, length)
        except RuntimeError:  # CVODES gave up: the response is diverging
            break
        x[:, first : first + length] = out
        state = out[:, -1]
        if not np.all(np.abs(state) < DIVERGED):
            break
    y_fun = loop.rhs.map(d.size)
    y = np.array(y_fun(x, d[None, :], np.zeros((1, d.size)), np.ones((1, d.size)))[1]).ravel()
    return x, y
