"""Figures of the certified redesign: the Pareto front and Figs 2-6 of both designs overlaid.

``pareto_figure(result)`` reads a saved ``design`` result (``pareto``, ``paper``, ``chosen``,
``objective_used``); ``overlay_figure(result)`` a saved ``redesign-scenarios`` result (arrays
``<fig>_t``, ``<fig>_tip_<design>``, ``<fig>_u_<design>`` for ``paper`` and ``redesign``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from workbench.results.record import Result

EVERY = 20  # plot one sample in twenty of the 1 kHz traces


def _peak(point: dict[str, Any]) -> tuple[float | None, bool]:
    """The worst-case figure of a point: its certified bound, else its found peak."""
    if point.get("bound") is not None:
        return float(point["bound"]), True
    value = point.get("found")
    return (None if value is None else float(value)), False


def pareto_figure(result: Result) -> Figure:
    """Worst-case peak (certified bound where there is one) against control RMS."""
    data = result.data
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.subplots()
    pts = [(p, *_peak(p)) for p in data.get("pareto", [])]
    for certified, marker, label in ((True, "o", "certified bound"), (False, "x", "found peak")):
        xs = [p["control_rms"] for p, v, c in pts if v is not None and c == certified]
        ys = [v for _, v, c in pts if v is not None and c == certified]
        if xs:
            ax.plot(xs, ys, marker, color="C0", ls="none", label=f"Pareto points ({label})")
    for key, style, label in (("chosen", "C2*", "chosen"), ("paper", "C3s", "paper's design")):
        p = data.get(key) or {}
        v, c = _peak(p)
        if v is not None and p.get("control_rms") is not None:
            kind = "bound" if c else "found"
            ax.plot(p["control_rms"], v, style, ms=11, ls="none", label=f"{label} ({kind})")
    ax.set_xlabel("control RMS over Figs 2-6 (V)")
    ax.set_ylabel(f"worst-case peak of mrac_smc at dbar {data.get('dbar', '')} V")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"ranked by {data.get('objective_used', '')}", fontsize=9)
    fig.tight_layout()
    return fig


def overlay_figure(result: Result) -> Figure:
    """Tip (mm) and control (V) of ``mrac_smc`` per scenario: paper's design and the redesign."""
    arrays = result.arrays
    names = list((result.data.get("scenarios") or {}).keys())
    fig = Figure(figsize=(7.0, 1.5 * max(len(names), 1)))
    axes = fig.subplots(len(names), 2, squeeze=False)
    limit = result.data.get("limit_v")
    for row, name in enumerate(names):
        t = np.asarray(arrays[f"{name}_t"])[::EVERY]
        for which, color in (("paper", "C3"), ("redesign", "C2")):
            tip = np.asarray(arrays[f"{name}_tip_{which}"])[::EVERY] * 1e3
            u = np.asarray(arrays[f"{name}_u_{which}"])[::EVERY]
            axes[row, 0].plot(t, tip, color=color, lw=0.7, label=which)
            axes[row, 1].plot(t, u, color=color, lw=0.7, label=which)
        if limit is not None:
            for sign in (1, -1):
                axes[row, 1].axhline(sign * limit, color="0.5", ls="--", lw=0.7)
        axes[row, 0].set_ylabel(f"{name}\ntip (mm)")
        axes[row, 1].set_ylabel("u (V)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig
