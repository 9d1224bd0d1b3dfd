"""The mode-shape figure: the first modes of the bare and the patched beam, patches shaded.

``mode_shapes_figure(result) -> Figure`` reads only a saved ``modes``
:class:`~workbench.results.record.Result`: arrays ``x``, ``bare_shapes``, ``with_patches_shapes``
(deflection at points along the beam, one column per mode, mass-normalised and signed with a
positive tip) and the data's ``bare``/``with_patches`` frequencies and ``patches`` spans.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from workbench.results.record import Result


def mode_shapes_figure(result: Result) -> Figure:
    """One panel per mode, bare and patched shapes overlaid, each scaled to unit tip deflection.

    Parameters
    ----------
    result
        The result of :func:`workbench.beam.modes.natural_frequencies` (fresh or loaded).

    Returns
    -------
    matplotlib.figure.Figure
    """
    data, arrays = result.data, result.arrays
    x = np.asarray(arrays["x"])
    bare = np.asarray(arrays["bare_shapes"])
    patched = np.asarray(arrays["with_patches_shapes"])
    k = bare.shape[1]
    fig = Figure(figsize=(6.0, 1.7 * k + 0.6))
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)
    for i in range(k):
        ax = axes[i][0]
        for spec in data.get("patches", {}).values():
            if spec["length"] > 0:
                ax.axvspan(spec["start"], spec["start"] + spec["length"], color="0.85", lw=0)
        for shape_, style, label, freqs in (
            (bare[:, i], "-", "bare", data["bare"]["hz"]),
            (patched[:, i], "--", "with patches", data["with_patches"]["hz"]),
        ):
            tip = shape_[-1] if abs(shape_[-1]) > 0 else 1.0
            ax.plot(x, shape_ / tip, style, lw=1.0, label=f"{label}, {freqs[i]:.3f} Hz")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_ylabel(f"mode {i + 1}", fontsize=8)
        ax.legend(fontsize=7, loc="upper left", frameon=False)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("x (m) from the clamp; shaded: patches")
    fig.suptitle(
        f"Mode shapes, {data['elements']} elements, parameters {data['parameters']}", fontsize=9
    )
    fig.tight_layout()
    return fig
