"""One of the paper's scenarios, every controller on the design and truth plants, with its plots.

Usage: python examples/scenario_plots.py [OUT_DIR]

Runs Fig. 2 (natural-frequency excitation, control on at 5 s) shortened to 10 s, prints the tip
metrics of each controller and writes ``fig2.png`` and ``fig2.svg`` into OUT_DIR (default: a new
temporary folder). Nothing is shown on screen.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import workbench as wb
from workbench.figures.scenario import scenario_figure


def main(out: Path) -> None:
    # 10 s instead of 40 s, and no C compilation of the loops, to keep the example fast
    short = {"scenarios.fig2.duration": 10.0, "simulation.jit": False}
    study = wb.with_overrides(wb.load_study(), short)
    result = wb.run_scenario(study, "fig2")
    for plant, block in result.data["plants"].items():
        print(f"{plant} plant: tip rms after switch-on (m)")
        for controller, metrics in block["controllers"].items():
            print(f"  {controller:10s} {metrics['rms_after_on']:.4g}")
        print(f"  the paper's claim (SMC helps): {block['verdict']['verdict']}")
    for path in scenario_figure(result, out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="fig2-")))
