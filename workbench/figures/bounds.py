"""Figures of the certified worst-case bounds, from a saved ``worstcase_bounds`` result.

``bracket_figure(result)``: per controller, the bracket found <= worst <= certified bound, with
the method that certified it (or the word "no certified bound"). ``region_figure(result)``: the
certified bound (solid line, filled dots) and the found worst case (dashed line, open dots: a lower
bound) against dbar for each controller; a controller without a certified bound at some dbar shows
a cross on the axis there (where certification stops), and a triangle on the axis at the first
dbar where the search finds the loop diverging (the falsified edge); points not computed (status
``skipped``) are left out. Results saved before the found worst was recorded draw the bounds only.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from workbench.results.record import Result


def _order(result: Result) -> list[str]:
    from workbench.control.loop import CONTROLLERS

    rows = result.data["controllers"]
    return [c for c in CONTROLLERS if c in rows] + [c for c in rows if c not in CONTROLLERS]


def bracket_figure(result: Result) -> Figure:
    """Horizontal bars from the worst case found to the certified bound, per controller."""
    rows = result.data["controllers"]
    names = _order(result)
    fig = Figure(figsize=(7.0, 0.45 * len(names) + 1.2))
    ax = fig.subplots()
    top = max(
        [float(rows[c]["found"]) for c in names] + [float(rows[c]["bound"] or 0) for c in names]
    )
    for i, c in enumerate(names):
        r = rows[c]
        found, bound = float(r["found"]), r["bound"]
        ax.plot([found], [i], "o", color="C3", ms=5, label="found" if i == 0 else None)
        if bound is not None:
            ax.plot([found, bound], [i, i], color="C0", lw=3, alpha=0.6)
            ax.plot([bound], [i], "|", color="C0", ms=14, mew=2,
                    label="certified bound" if "certified bound" not in
                    ax.get_legend_handles_labels()[1] else None)  # fmt: skip
            label = f"{r['method']}, found/bound {100 * float(r['fraction_of_bound']):.2f} %"
        else:
            label = "no certified bound"
        ax.text(1.08 * top, i, label, va="center", fontsize=7)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlim(0, 1.9 * top)
    ax.invert_yaxis()
    ax.set_xlabel(
        f"peak |y| (V), dbar = {result.data['dbar']:g}, T = {result.data['horizon_s']:g} s"
    )
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def region_figure(result: Result) -> Figure:
    """Certified bound against dbar, log-log, one line per controller; crosses: no bound."""
    rows = result.data["controllers"]
    dbar = np.asarray(result.data["region_dbar"], float)
    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.subplots()
    floor = min((float(v) for c in rows for v in rows[c]["region"] if v is not None), default=1e-3)
    for k, c in enumerate(_order(result)):
        values = np.array([np.nan if v is None else v for v in rows[c]["region"]], float)
        status = rows[c].get("region_status") or ["none"] * len(values)
        color = f"C{k}"
        ok = np.isfinite(values)
        missing = np.array([st == "none" for st in status])
        if ok.any():
            ax.plot(dbar[ok], values[ok], "o-", color=color, ms=3, lw=1, label=c)
        found = rows[c].get("region_found")
        if found is not None:
            low = np.array([np.nan if v is None else v for v in found], float)
            seen = np.isfinite(low) & (low > 0)
            if seen.any():
                ax.plot(dbar[seen], low[seen], "o--", color=color, ms=3, lw=0.8, mfc="none",
                        label=f"{c}: found")  # fmt: skip
        edge = rows[c].get("diverged_dbar")
        if edge is not None:
            ax.plot([edge], [(0.5 - 0.04 * k) * floor], "v", ms=7, color=color,
                    label=f"{c}: diverges")  # fmt: skip
        if missing.any():
            level = np.full(missing.sum(), (0.7 - 0.06 * k) * floor)  # crosses side by side
            ax.plot(dbar[missing], level, "x", ms=6, color=color, label=f"{c}: not certified")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(dbar, [f"{v:g}" for v in dbar])
    ax.minorticks_off()
    ax.set_xlabel("dbar (V)")
    ax.set_ylabel("peak |y| (V): certified bound, found")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(
        "Certified region: proven bound (solid) above the found worst (dashed) up to the falsified"
        " edge",
        fontsize=9,
        loc="left",
    )
    fig.tight_layout()
    return fig
