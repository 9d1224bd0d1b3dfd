"""The sweep figure: a tip metric and the control effort of each controller over the grid.

``sweep_figure(result, *, metric="rms_after_on") -> matplotlib.figure.Figure`` reads only a saved
``sweep`` :class:`~workbench.results.record.Result` (``data["points"]`` and, for Monte Carlo runs,
the per-seed arrays ``<controller>.<metric>``):

- one swept parameter: the parameter on the x axis, one line per controller; the left panel is
  *metric* of the tip displacement (mm), the right one ``control_rms`` (V); with noise seeds the
  lines are the means and the shaded bands the 5-95 % quantiles;
- several parameters: the first on the x axis, one line style per combination of the others;
- no parameter (a plain Monte Carlo run): histograms of the per-seed samples.

Points that failed or did not finish are left out (gaps), and the title says so.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from workbench.pipeline.sweeps import controller_order
from workbench.results.record import Result

LABELS = {
    "open_loop": "open loop",
    "fixed": "non-adaptive",
    "fixed_smc": "non-adaptive + SMC",
    "mrac": "MRAC",
    "mrac_smc": "MRAC + SMC",
    "ideal": "ideal (theta*)",
}
TIP_METRICS = ("rms", "peak", "rms_after_on", "peak_after_on")
STYLES = ("-", "--", ":", "-.")


def _value(metrics: dict[str, Any] | None, controller: str, metric: str) -> tuple[float, ...]:
    """(value, low, high): the value (mean for seeds) and its 5/95 % band; NaN if absent."""
    entry = (metrics or {}).get(controller, {}).get(metric)
    if isinstance(entry, dict):
        return float(entry["mean"]), float(entry["q05"]), float(entry["q95"])
    if isinstance(entry, int | float):
        return float(entry), float(entry), float(entry)
    if entry == "inf":
        return (np.inf,) * 3
    return (np.nan,) * 3


def _scale(metric: str) -> tuple[float, str]:
    return (1e3, "mm") if metric in TIP_METRICS else (1.0, "V")


def _grid_axes(ax: Any, data: dict[str, Any], controllers: list[str], metric: str) -> None:
    points, params = data["points"], data["params"]
    first, others = params[0], params[1:]
    scale, unit = _scale(metric)
    combos = list(dict.fromkeys(tuple(p["params"][k] for k in others) for p in points))
    for (ci, c), (si, combo) in itertools.product(enumerate(controllers), enumerate(combos)):
        chosen = [p for p in points if tuple(p["params"][k] for k in others) == combo]
        x = np.array([p["params"][first] for p in chosen], float)
        vals = np.array([_value(p.get("metrics"), c, metric) for p in chosen], float) * scale
        vals[~np.isfinite(vals)] = np.nan
        suffix = ", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in zip(others, combo, strict=True))
        label = LABELS.get(c, c) + (f" ({suffix})" if suffix else "")
        style = STYLES[si % len(STYLES)]
        ax.plot(x, vals[:, 0], style, marker="o", ms=3, color=f"C{ci}", label=label, lw=1.2)
        if data.get("seeds"):
            ax.fill_between(x, vals[:, 1], vals[:, 2], color=f"C{ci}", alpha=0.15, lw=0)
    ax.set_xlabel(first)
    ax.set_ylabel(f"{metric} ({unit})")
    ax.grid(alpha=0.3)


def _histograms(ax: Any, result: Result, controllers: list[str], metric: str) -> None:
    scale, unit = _scale(metric)
    for ci, c in enumerate(controllers):
        samples = np.asarray(result.arrays.get(f"{c}.{metric}", np.empty(0)), float).ravel()
        samples = samples[np.isfinite(samples)] * scale
        if samples.size:
            ax.hist(
                samples,
                bins=min(30, max(5, samples.size // 3)),
                alpha=0.5,
                color=f"C{ci}",
                label=LABELS.get(c, c),
            )
    ax.set_xlabel(f"{metric} ({unit})")
    ax.set_ylabel("seeds")
    ax.grid(alpha=0.3)


def sweep_figure(result: Result, *, metric: str = "rms_after_on") -> Figure:
    """Draw a sweep (or Monte Carlo) result; see the module docstring.

    Parameters
    ----------
    result : Result
        A ``sweep`` result, as returned by :func:`workbench.pipeline.sweeps.run_sweep` or
        loaded back.
    metric : str
        Tip metric of the left panel (``rms``, ``peak``, ``rms_after_on``, ``peak_after_on``).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: *metric* and ``control_rms``.
    """
    data = result.data
    points = data["points"]
    controllers = controller_order(points)
    fig = Figure(figsize=(10.0, 3.8))
    axes = fig.subplots(1, 2, squeeze=False)
    for ax, m in zip(axes[0], (metric, "control_rms"), strict=True):
        if data["params"]:
            _grid_axes(ax, data, controllers, m)
        else:
            _histograms(ax, result, controllers, m)
    axes[0][0].legend(fontsize=7, loc="best")
    status = "" if data.get("complete", True) else " - INCOMPLETE"
    failed = sum(1 for p in points if p.get("status") != "done")
    if failed:
        status += f" ({failed} of {len(points)} points missing or failed)"
    seeds = ""
    if data.get("seeds"):
        shown = "mean and 5-95 % over" if data["params"] else "distribution over"
        seeds = f", {shown} {data['seeds']} noise seeds"
    over = ", ".join(data["params"]) or "noise seeds"
    fig.suptitle(f"{data['scenario']}: sweep over {over}{seeds}{status}", fontsize=10)
    fig.tight_layout()
    return fig
