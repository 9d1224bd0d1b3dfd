"""``workbench sweep``: a scenario over a grid of study parameters (or noise seeds)."""

from __future__ import annotations

import argparse

from workbench.commands.options import choice, positive_int, value_list
from workbench.results.record import Result
from workbench.runtime.limits import MAX_SEEDS, MAX_WORKERS
from workbench.study.model import Study

HELP = "run a scenario over a grid of study parameters"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument("--param", action="append", default=[], help="dotted study path (repeatable)")
    p.add_argument("--values", action="append", type=value_list, default=[], help="V1,V2,...")
    p.add_argument("--scenario", required=True)
    p.add_argument("--executor", type=choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--seeds", type=positive_int("--seeds", MAX_SEEDS), default=None)
    p.add_argument("--worstcase", action="store_true")
    p.add_argument("--workers", type=positive_int("--workers", MAX_WORKERS), default=None)


def command(
    *,
    study: Study,
    param: list[str],
    values: list[list[float]],
    scenario: str,
    executor: str = "local",
    scheduler: str | None = None,
    seeds: int | None = None,
    worstcase: bool = False,
    workers: int | None = None,
) -> Result:
    """:func:`workbench.pipeline.sweeps.run_sweep`."""
    from workbench.pipeline.sweeps import run_sweep

    return run_sweep(
        study=study,
        param=param,
        values=values,
        scenario=scenario,
        executor=executor,
        scheduler=scheduler,
        seeds=seeds,
        worstcase=worstcase,
        workers=workers,
    )


def format_text(result: Result) -> str:
    """Plain-text table of the sweep (``rms_after_on`` per controller), then any notes."""
    from workbench.pipeline.sweeps import table

    header, rows = table(result)
    data = result.data
    width = max(12, *(len(h) for h in header))
    cells = [[f"{c:.6g}" if isinstance(c, float) else str(c) for c in row] for row in rows]
    lines = [
        f"sweep of {data['scenario']} over {', '.join(data['params']) or 'noise seeds'}"
        + (f" ({data['seeds']} seeds, means)" if data["seeds"] else "")
        + ("" if data["complete"] else f"  INCOMPLETE: {data['tasks_done']}/{data['tasks_total']}")
    ]
    lines += ["  ".join(c.rjust(width) for c in row) for row in [header, *cells]]
    return "\n".join(lines + data.get("notes", []))
