"""The scenario figure, laid out like the paper's Figs 2-6: tip response of each controller.

``scenario_figure(result, folder) -> list[Path]`` draws one row per controller (open loop,
non-adaptive, adaptive, adaptive + SMC, ideal; shared axes, time in s, tip displacement in mm)
and one column per simulated plant (design, truth), with the instant the control switches on
marked, and writes ``<scenario>.png`` and ``<scenario>.svg`` (or the one of them asked for)
into *folder*. Traces are thinned to their min/max envelope (:mod:`workbench.figures.envelope`).
It reads only the saved :class:`~workbench.results.record.Result` (arrays ``t``,
``tip_<controller>``, and the ``<plant>_``-prefixed ones of the second plant).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from workbench.control.loop import CONTROLLERS
from workbench.errors import ParameterError
from workbench.figures.envelope import envelope
from workbench.results.outputs import atomic_write_bytes
from workbench.results.record import Result

TITLES = {
    "open_loop": "open loop",
    "fixed": "non-adaptive (theta fixed at theta(0))",
    "fixed_smc": "non-adaptive + sliding-mode compensator",
    "mrac": "adaptive (MRAC)",
    "mrac_smc": "adaptive + sliding-mode compensator",
    "ideal": "ideal (theta = theta*)",
}


def scenario_figure(
    result: Result, folder: Path, formats: tuple[str, ...] = ("png", "svg")
) -> list[Path]:
    """Write ``<scenario>.<format>`` of *result* for each of *formats* (``png``, ``svg``) into
    *folder*; return their paths."""
    unknown = sorted(set(formats) - {"png", "svg"})
    if unknown or not formats:
        raise ParameterError(f"formats must be a non-empty subset of png, svg, got {formats!r}")
    data, arrays = result.data, result.arrays
    first = data.get("plant", next(iter(data["plants"])))  # its arrays carry no prefix
    plants = [first, *[p for p in data["plants"] if p != first]]
    run = data["plants"][plants[0]]["controllers"]
    # saved JSON has sorted keys: restore the paper's order (open loop ... adaptive + SMC)
    controllers = [c for c in CONTROLLERS if c in run] + [c for c in run if c not in CONTROLLERS]
    fig = Figure(figsize=(5.0 * len(plants), 1.6 * len(controllers) + 0.8))
    axes = fig.subplots(
        len(controllers),
        len(plants),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
    for j, which in enumerate(plants):
        prefix = "" if j == 0 else f"{which}_"
        t = arrays[f"{prefix}t"]
        on = data["plants"][which]["setup"]["controller"]["control_on_s"]
        for i, c in enumerate(controllers):
            ax = axes[i][j]
            tip = arrays[f"{prefix}tip_{c}"]
            ax.plot(*envelope(t, np.asarray(tip) * 1e3), lw=0.7, color="C0")
            if on:
                ax.axvline(on, color="0.5", ls="--", lw=0.8)
            m = data["plants"][which]["controllers"][c]
            label = (
                "diverged" if m["diverged"] else f"rms after on {m['rms_after_on'] * 1e3:.3g} mm"
            )
            ax.set_title(f"{TITLES.get(c, c)}: {label}", fontsize=8, loc="left")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel("tip (mm)", fontsize=8)
            ax.tick_params(labelsize=7)
        axes[-1][j].set_xlabel("time (s)", fontsize=8)
        axes[0][j].annotate(
            f"{which} plant",
            xy=(0.5, 1.35),
            xycoords="axes fraction",
            ha="center",
            fontsize=10,
            fontweight="bold",
        )
    fig.suptitle(f"{data['scenario']}: {data.get('description', '')}", fontsize=10)
    fig.tight_layout()
    folder = Path(folder)
    paths = []
    for ext in formats:
        buf = io.BytesIO()
        meta = {"Date": None} if ext == "svg" else {}
        with matplotlib.rc_context({"svg.hashsalt": "beam-workbench"}):  # reproducible SVG ids
            fig.savefig(buf, format=ext, dpi=120, metadata=meta)
        paths.append(atomic_write_bytes(folder / f"{data['scenario']}.{ext}", buf.getvalue()))
    return paths
