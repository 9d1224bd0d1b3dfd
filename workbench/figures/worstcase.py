"""The worst-case figure: the worst disturbance found and the response it causes.

``worstcase_figure(result) -> Figure`` reads only a saved ``worstcase``
:class:`~workbench.results.record.Result`: arrays ``t_cells``/``d_cells`` (the piecewise-constant
disturbance), ``t``/``y`` (fixed-step response), optionally ``t_cvodes``/``y_cvodes`` (the
re-simulation) and ``d_bound_signal`` (the analytic worst signal of a linear loop), and the data's
``found``, ``bound``, ``dbar`` and labels. Long traces are thinned to their min/max envelope
(:mod:`workbench.figures.envelope`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from workbench.figures.envelope import BUCKETS, envelope
from workbench.results.record import Result


def worstcase_figure(result: Result) -> Figure:
    """Two panels: ``d(t)`` (with the analytic worst signal, if known) and ``y(t)``.

    Parameters
    ----------
    result
        The result of :func:`workbench.worstcase.search.driver.search_worst_case` (fresh or loaded).

    Returns
    -------
    matplotlib.figure.Figure
    """
    data, arrays = result.data, result.arrays
    fig = Figure(figsize=(7.0, 4.6))
    ax_d, ax_y = fig.subplots(2, 1, sharex=True)
    t_cells = np.asarray(arrays["t_cells"])
    grid = float(data.get("grid_s", t_cells[1] - t_cells[0] if t_cells.size > 1 else 1.0))
    edges = np.append(t_cells, t_cells[-1] + grid) if t_cells.size else t_cells
    d = np.asarray(arrays["d_cells"])

    def stairs(values: np.ndarray, **style: object) -> None:
        if values.size <= 2 * BUCKETS:
            ax_d.stairs(values, edges, **style)
        else:  # thousands of cells: their envelope, held over each kept cell
            ax_d.plot(*envelope(t_cells, values), drawstyle="steps-post", **style)

    if "d_bound_signal" in arrays:
        ref = np.asarray(arrays["d_bound_signal"])
        stairs(ref, color="0.7", lw=2.5, label="dbar sign h(T - t)")
    stairs(d, color="C3", lw=1.0, label=f"worst found ({data['method']})")
    dbar = float(data["dbar"])
    ax_d.set_ylim(-1.15 * dbar, 1.15 * dbar)
    ax_d.set_ylabel("d (V)")
    ax_d.legend(loc="upper left", fontsize=7, ncol=2)
    ax_y.plot(*envelope(arrays["t"], arrays["y"]), color="C0", lw=0.8, label="RK4")
    if "y_cvodes" in arrays:
        ax_y.plot(
            *envelope(arrays["t_cvodes"], arrays["y_cvodes"], BUCKETS // 4),
            ".",
            ms=1.5,
            color="C1",
            label="CVODES re-simulation",
        )
    bound = data.get("bound")
    if bound and data["objective"] in ("peak", "final"):
        for sign in (1, -1):
            ax_y.axhline(sign * bound, color="k", ls="--", lw=0.7)
        method = (data.get("bound_details") or {}).get("method", "certified")
        ax_y.text(0.01, 0.92, f"{method} bound {bound:.4g}", transform=ax_y.transAxes, fontsize=7)
    ax_y.set_xlabel("t (s)")
    ax_y.set_ylabel("y")
    ax_y.legend(loc="lower left", fontsize=7)
    fig.suptitle(
        f"{data['controller']} ({data['plant']} plant): worst {data['objective']} "
        f"{data['found']:.4g}",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
