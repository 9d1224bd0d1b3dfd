"""The worst bounded disturbance of the fixed-gain loop, bracketed: found <= true worst <= bound.

Usage: python examples/worst_case_bracket.py [OUT_DIR]

The search (a gradient method on the piecewise-constant disturbance) gives a lower bound, the
analytic l1 bound of the linear loop an upper bound; the true worst peak lies between them.
Writes the worst disturbance and the response as ``worst_case.png`` into OUT_DIR (default: a
new temporary folder).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from matplotlib.figure import Figure

import workbench as wb


def main(out: Path) -> None:
    study = wb.with_overrides(wb.load_study(), {"worstcase.horizon": 5.0})
    wc = wb.worst_case(study, controller="fixed", objective="peak")
    found, bound = wc.bracket
    assert found is not None and bound is not None and found <= bound
    print(f"|d| <= {wc.dbar:g} V over {wc.horizon_s:g} s, {wc.controller} controller:")
    print(f"  found {found:.6g} <= worst case <= bound {bound:.6g}")
    print(f"  the search reached {100 * wc.fraction_of_bound:.3f} % of the bound")
    fig = Figure(figsize=(7.0, 4.0))
    ax_d, ax_y = fig.subplots(2, 1, sharex=True)
    ax_d.step(wc.arrays["t_cells"], wc.arrays["d_cells"], where="post")
    ax_d.set_ylabel("d (V)")
    ax_y.plot(wc.arrays["t"], wc.arrays["y"])
    ax_y.axhline(bound, ls="--", c="k", label="bound")
    ax_y.axhline(-bound, ls="--", c="k")
    ax_y.set_ylabel("y")
    ax_y.set_xlabel("t (s)")
    ax_y.legend(loc="lower right")
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "worst_case.png", dpi=110)
    print(f"wrote {out / 'worst_case.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="worst-")))
