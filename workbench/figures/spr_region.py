r"""Where the rel-deg-2 condition holds: the SPR region of :math:`W_m(s)(s + p_0)`.

``spr_region_figure(result, folder) -> list[Path]`` draws, in the plane of the reference model's
damping :math:`\zeta_m` and natural frequency :math:`\omega_m`, the grid points where the exact
test of :mod:`workbench.verify.spr` finds :math:`W_m(s)(s + p_0)` SPR at the design's
:math:`p_0`, the analytic boundaries :math:`2\zeta_m\omega_m = p_0` for a few :math:`p_0`, and
the design point. It reads only the saved ``prove`` Result (arrays ``spr_region_*``) and writes
``spr_region.png`` and ``spr_region.svg`` into *folder*.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from workbench.errors import ParameterError
from workbench.results.outputs import atomic_write_bytes
from workbench.results.record import Result


def spr_region_figure(result: Result, folder: Path) -> list[Path]:
    """Write ``spr_region.png`` and ``spr_region.svg`` of a ``prove`` result into *folder*.

    Parameters
    ----------
    result : Result
        A saved ``workbench prove`` result holding the ``spr_region_*`` arrays.
    folder : Path
        Output folder (created if missing).

    Returns
    -------
    list of Path
        The PNG and SVG files written.
    """
    arrays = result.arrays
    need = ("spr_region_zeta", "spr_region_omega", "spr_region_spr", "spr_region_design")
    missing = [k for k in need if k not in arrays]
    if missing:
        raise ParameterError(f"result must hold the arrays {list(need)}, missing {missing}")
    zeta, omega = np.asarray(arrays["spr_region_zeta"]), np.asarray(arrays["spr_region_omega"])
    spr = np.asarray(arrays["spr_region_spr"]).astype(bool)
    p0, z0, w0 = (float(v) for v in arrays["spr_region_design"])
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    Z, W = np.meshgrid(zeta, omega, indexing="ij")
    ax.scatter(Z[spr], W[spr], s=9, c="tab:green", label=f"SPR (exact test), p0 = {p0:g}")
    ax.scatter(Z[~spr], W[~spr], s=9, c="lightgray", label="not SPR")
    zz = np.linspace(max(zeta.min(), 1e-3), zeta.max(), 200)
    for p, style in ((0.5 * p0, ":"), (p0, "-"), (2.0 * p0, "--")):
        ax.plot(zz, p / (2.0 * zz), "k" + style, lw=1.2, label=f"2 zeta_m omega_m = {p:g}")
    ax.plot([z0], [w0], "r*", ms=14, label=f"design (zeta_m {z0:.4f}, omega_m {w0:.3f})")
    ax.set_xlim(zeta.min(), zeta.max())
    ax.set_ylim(omega.min(), omega.max())
    ax.set_xlabel("reference damping zeta_m")
    ax.set_ylabel("reference natural frequency omega_m (rad/s)")
    ax.set_title("W_m(s)(s + p0) SPR iff p0 < 2 zeta_m omega_m")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=120)
        out.append(atomic_write_bytes(folder / f"spr_region.{ext}", buf.getvalue()))
    return out
