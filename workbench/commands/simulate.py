"""``workbench simulate``: one scenario, every controller, on the design and truth plants."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from workbench.commands.options import folder, progress_lines
from workbench.control.loop import CONTROLLERS
from workbench.results.outputs import check_output
from workbench.results.record import Result
from workbench.study.model import Study

HELP = "simulate one scenario for every controller"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--out", type=folder("--out"), default=None)
    parser.set_defaults(quiet=not progress_lines())  # the run's steps stay quiet


def command(*, study: Study, scenario: str, out: Path | None = None, quiet: bool = True) -> Result:
    """:func:`workbench.sim.scenario.run_scenario`: every controller on the design and truth plants.

    With *out*, saves the result (``result.json`` + ``arrays.npz``) and writes the figure
    ``figures/<scenario>.png`` and ``.svg`` into that folder. Without *quiet* (the command line
    on a terminal, or with ``WORKBENCH_PROGRESS=1``), a progress line on stderr as each
    simulation starts.
    """
    from workbench.figures.scenario import scenario_figure
    from workbench.sim.scenario import run_scenario

    if out is not None:
        out = check_output(out)  # before computing: never replace a user's folder
    result = run_scenario(study, scenario, quiet=quiet)
    if out is not None:
        result.save(out)
        scenario_figure(result, Path(out) / "figures")
    return result


def format_text(result: Result) -> str:
    """A readable metrics table per plant, with the verdict on the paper's claim."""
    data = result.data
    lines = [f"scenario {data['scenario']}: {data.get('description', '')}"]
    for which, block in data["plants"].items():
        lines.append("")
        lines.append(f"{which} plant (tip in m, control in V)")
        lines.append(
            f"  {'controller':10s} {'rms':>10s} {'peak':>10s} {'rms_after_on':>13s} "
            f"{'control_rms':>12s}"
        )
        table = block["controllers"]
        for c in [c for c in CONTROLLERS if c in table] + [
            c for c in table if c not in CONTROLLERS
        ]:
            m = table[c]
            cells = [_fmt(m[k]) for k in ("rms", "peak", "rms_after_on", "control_rms")]
            lines.append(
                f"  {c:10s} {cells[0]:>10s} {cells[1]:>10s} {cells[2]:>13s} {cells[3]:>12s}"
                + ("  DIVERGED" if m["diverged"] else "")
            )
        v = block["verdict"]
        ratio = v.get("ratio_mrac_smc_to_mrac")
        extra = f" (mrac_smc/mrac rms_after_on = {ratio:.3f})" if isinstance(ratio, float) else ""
        fixed = v.get("ratio_mrac_to_fixed")
        if isinstance(fixed, float):
            extra += f"; mrac/fixed = {fixed:.3f}"
        lines.append(f"  paper's claim: {v['verdict']}{extra}")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, int | float) else str(v)
