"""``workbench worstcase``: search the worst bounded disturbance, check it, report it."""

from __future__ import annotations

import argparse
from pathlib import Path

from workbench.commands.options import choice, folder, positive_float, positive_int
from workbench.control.loop import CONTROLLERS
from workbench.results.outputs import check_output
from workbench.results.record import Result
from workbench.runtime.limits import MAX_BUDGET
from workbench.study.model import Study
from workbench.worstcase.problem import METHODS, OBJECTIVES

HELP = "search the worst bounded disturbance"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    p = parser
    p.add_argument("--controller", type=choice("--controller", CONTROLLERS), required=True)
    p.add_argument("--objective", type=choice("--objective", OBJECTIVES), default="peak")
    p.add_argument("--method", type=choice("--method", METHODS), default="ocp")
    p.add_argument("--budget", type=positive_int("--budget", MAX_BUDGET), default=None)
    p.add_argument("--plant", type=choice("--plant", ("design", "truth")), default=None)
    p.add_argument("--dbar", type=positive_float("--dbar"), default=None)
    p.add_argument(
        "--drift-from",
        type=choice("--drift-from", ("theta_star", "theta0")),
        default="theta_star",
        help="reference of the drift objective",
    )
    p.add_argument(
        "--for-all-t",
        action="store_true",
        help="also certify sup over all t >= 0 (bound_details.for_all_t; not the adaptive loops)",
    )
    p.add_argument("--out", type=folder("--out"), default=None)


def command(
    *,
    study: Study,
    controller: str,
    objective: str = "peak",
    method: str = "ocp",
    budget: int | None = None,
    plant: str | None = None,
    dbar: float | None = None,
    drift_from: str = "theta_star",
    for_all_t: bool = False,
    out: Path | None = None,
) -> Result:
    """:func:`workbench.worstcase.search.driver.search_worst_case`; with *out*, saves the
    result (arrays included) and the figure ``figures/worstcase.png`` into that folder.

    ``drift_from`` (objective ``drift`` only) measures the drift from ``theta_star`` or from
    ``theta0``. A KeyboardInterrupt during the search keeps the best signal so far
    (``interrupted: true``). The certificate comes through the persistent certificate cache
    (:mod:`workbench.pipeline.shared`), as in ``workbench run``: asking again for the same
    problem reads the verified entry instead of proving it again.
    """
    import functools

    from workbench.pipeline.shared import certify_shared
    from workbench.worstcase.search.driver import search_worst_case

    if out is not None:
        out = check_output(out)  # before searching: never replace a user's folder
    result = search_worst_case(
        study=study,
        controller=controller,
        objective=objective,
        method=method,
        budget=budget,
        plant=plant,
        dbar=dbar,
        drift_from=drift_from,
        for_all_t=for_all_t,
        certify=functools.partial(certify_shared, study.hash),
    )
    if out is not None:
        result.save(out)
        from workbench.figures.worstcase import worstcase_figure

        fig = worstcase_figure(result)
        figure = Path(out) / "figures" / "worstcase.png"
        figure.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(figure, dpi=120)
    return result


def format_text(result: Result) -> str:
    """A few lines for a terminal."""
    d = result.data
    bound = d.get("bound")
    info = d.get("bound_details") or {}
    frac = (
        f" ({100 * d['fraction_of_bound']:.3f} % of the certified bound {bound:.6g}, "
        f"{info.get('method')})"
        if bound
        else f" (no certified bound: {info.get('reason')})"
    )
    lines = [
        f"worst case of {d['controller']} on the {d['plant']} plant, objective {d['objective']}, "
        f"|d| <= {d['dbar']:g} over {d['horizon_s']:g} s",
        f"  {d['method']}: found {d['found']:.6g}{frac}",
        f"  {d['simulations']} simulations, {d['wall_s']:.2f} s"
        + (" (interrupted: best so far)" if d.get("interrupted") else ""),
    ]
    re = d.get("resimulation")
    if re:
        lines.append(
            f"  CVODES re-simulation {re['value']:.6g} vs RK4 {re['rk4_same_times']:.6g} "
            f"(relative difference {re['rel_diff']:.2e})"
        )
    return "\n".join(lines)
