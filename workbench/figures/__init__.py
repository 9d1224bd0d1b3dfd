"""Matplotlib figures, one module per kind of result.

Every drawing function builds a :class:`matplotlib.figure.Figure` directly, without pyplot, so that
drawing needs no display and never changes the backend a user (or a notebook) chose:
:mod:`~workbench.figures.scenario` (a scenario's controllers over time),
:mod:`~workbench.figures.envelope` (min/max envelopes of long signals, used by the others),
:mod:`~workbench.figures.modes` (mode shapes), :mod:`~workbench.figures.spr_region` (the SPR region
of the plant parameters), :mod:`~workbench.figures.worstcase` (a worst-case signal and its
response), :mod:`~workbench.figures.bounds` (found against certified bounds, the certified region),
:mod:`~workbench.figures.sweep` (a parameter sweep) and :mod:`~workbench.figures.redesign` (the
Pareto front and the redesign overlay).
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "scenario_figure",
    "mode_shapes_figure",
    "spr_region_figure",
    "worstcase_figure",
    "bracket_figure",
    "region_figure",
    "sweep_figure",
    "pareto_figure",
    "overlay_figure",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.figures.bounds import bracket_figure, region_figure
    from workbench.figures.modes import mode_shapes_figure
    from workbench.figures.redesign import overlay_figure, pareto_figure
    from workbench.figures.scenario import scenario_figure
    from workbench.figures.spr_region import spr_region_figure
    from workbench.figures.sweep import sweep_figure
    from workbench.figures.worstcase import worstcase_figure

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "scenario_figure": "workbench.figures.scenario",
        "mode_shapes_figure": "workbench.figures.modes",
        "spr_region_figure": "workbench.figures.spr_region",
        "worstcase_figure": "workbench.figures.worstcase",
        "bracket_figure": "workbench.figures.bounds",
        "region_figure": "workbench.figures.bounds",
        "sweep_figure": "workbench.figures.sweep",
        "pareto_figure": "workbench.figures.redesign",
        "overlay_figure": "workbench.figures.redesign",
    },
)
