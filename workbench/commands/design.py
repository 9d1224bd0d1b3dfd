"""``workbench design``: re-tune the controller to a certified margin and worst case."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from workbench.commands.options import choice, positive_int
from workbench.results.record import Result
from workbench.runtime.limits import MAX_BOX_CERTIFICATES, MAX_WORKERS
from workbench.study.model import Study

HELP = "re-tune the controller to a certified margin and worst case"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument("--out", type=Path, required=True, help="study file to write (.toml)")
    p.add_argument("--executor", type=choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--workers", type=positive_int("--workers", MAX_WORKERS), default=None)
    p.add_argument(
        "--box-budget",
        type=positive_int("--box-budget", MAX_BOX_CERTIFICATES),
        default=None,
        help="sub-box certificates for the bound over the uncertainty box (default 192)",
    )


def command(
    *,
    study: Study,
    out: Path,
    executor: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    box_budget: int | None = None,
) -> Result:
    """:func:`workbench.design.retune.retune`: design, check, write *out* and ``out.json``."""
    from workbench.design.retune import retune

    return retune(
        study=study,
        out=out,
        executor=executor,
        scheduler=scheduler,
        workers=workers,
        box_budget=box_budget,
    )


def format_text(result: Result) -> str:
    """A few lines: the chosen design beside the paper's, and where the study was written."""
    from workbench.design.retune import FIGURES

    d = result.data
    c, p = d["chosen"], d["paper"]

    def fig(v: Any) -> str:
        return "-" if v is None else f"{v:.4g}"

    lines = [
        f"objective: {d['objective']} (ranked by {d['objective_used']})",
        f"{'':14s} {'paper':>10s} {'chosen':>10s}",
    ]
    for key in ("bound", "found", "kyp_margin", "control_peak_v", "control_rms"):
        lines.append(f"{key:14s} {fig(p[key]):>10s} {fig(c[key]):>10s}")
    for key in FIGURES:
        lines.append(f"{key:14s} {fig(p['parameters'][key]):>10s} {fig(c['parameters'][key]):>10s}")
    r = d["robust"]
    lines.append(
        f"robust over the box: KYP {'certified' if r['kyp']['certified'] else 'not certified'}, "
        f"bound {'certified' if r['bound']['certified'] else 'not certified'}; worst plant found "
        f"peak {fig((r['worst_plant'] or {}).get('found'))}"
    )
    k = d.get("ranking")
    if k:
        lines.append(
            f"ranked by {k['by']}: {k['certified']} of {k['tried']} candidates certified "
            f"({k['extra_certified']} beyond the Pareto points), {k['discarded']} discarded, "
            f"{k['unranked']} left unranked"
        )
    lines.append(
        f"{len(d['pareto'])} Pareto points; wrote {d['study_file']} and {d['result_file']}"
    )
    return "\n".join(lines)
