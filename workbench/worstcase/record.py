"""The record of one worst-case search: :class:`WorstCase`, the bracket ``found <= bound``.

``WorstCase.from_dict(result.data)`` reads the document that ``workbench worstcase --json``
prints (without its ``provenance``) and ``to_dict()`` gives that document back, key for key and
in the same order. The keys of DESIGN.md's contract are typed attributes; every other key (grid,
resimulation, details, ...) is kept in :attr:`WorstCase.extra`. :func:`worst_case` runs one
search (:func:`workbench.worstcase.search.driver.search_worst_case`) and returns its record.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.notebook import html_table

if TYPE_CHECKING:
    from workbench.results.record import Result
    from workbench.study.model import Study

__all__ = ["WorstCase", "worst_case"]

#: Key order of the ``worstcase`` document (typed attributes and extra keys together).
ORDER = (
    "controller",
    "objective",
    "plant",
    "dbar",
    "horizon_s",
    "grid_s",
    "grid_method",
    "dt_s",
    "window_start_s",
    "rate_bound",
    "energy_bound",
    "found",
    "found_rk4",
    "bound",
    "fraction_of_bound",
    "bound_details",
    "method",
    "simulations",
    "gradients",
    "wall_s",
    "interrupted",
    "details",
    "setup",
)
TYPED = (
    "controller",
    "objective",
    "plant",
    "dbar",
    "horizon_s",
    "found",
    "bound",
    "fraction_of_bound",
    "bound_details",
    "method",
    "simulations",
    "wall_s",
    "setup",
)


def _float(value: Any) -> float | None:
    return None if value is None else float(value)


@dataclass(frozen=True, eq=False)
class WorstCase:
    """The worst bounded disturbance a search found, beside the bound on every disturbance.

    Attributes
    ----------
    controller, objective, plant : str
        What was searched: e.g. ``"fixed"``, ``"peak"`` on the ``"design"`` plant.
    dbar : float
        The disturbance bound ``|d(t)| <= dbar`` (V).
    horizon_s : float
        Length of the horizon searched (s).
    found : float or None
        The objective of the worst signal found, re-simulated by CVODES (a lower bound on the
        true worst case).
    bound : float or None
        An upper bound on the objective over every admissible disturbance, or None when there
        is none (``bound_details`` then says why).
    fraction_of_bound : float or None
        ``found / bound``.
    bound_details : dict or None
        How the bound was obtained (method, certification, candidates).
    method : str
        The search method (``ocp``, ``global`` or ``random``).
    simulations : int
        Simulations the search used.
    wall_s : float
        Seconds the search took.
    setup : dict
        The closed loop searched, as ``workbench simulate`` prints it.
    extra : dict
        Every other key of the document, in its order.
    arrays : dict
        The signals behind the numbers when read from a :class:`~workbench.results.record.Result`
        (``d_cells`` the worst disturbance on its grid ``t_cells``, ``t``/``y`` its response,
        ``d_bound_signal`` the analytic worst signal of a linear loop); not part of the JSON.

    Examples
    --------
    >>> from workbench.worstcase.record import WorstCase
    >>> doc = {"controller": "fixed", "objective": "peak", "plant": "design", "dbar": 1.0,
    ...        "horizon_s": 20.0, "found": 0.2162, "bound": 0.2163, "fraction_of_bound": 0.9995,
    ...        "bound_details": {"peak": 0.2163}, "method": "ocp", "simulations": 4,
    ...        "wall_s": 1.5, "setup": {}}
    >>> wc = WorstCase.from_dict(doc)
    >>> wc.bracket, wc.to_dict() == doc
    ((0.2162, 0.2163), True)
    """

    controller: str
    objective: str
    plant: str
    dbar: float
    horizon_s: float
    found: float | None
    bound: float | None
    fraction_of_bound: float | None
    bound_details: dict[str, Any] | None
    method: str
    simulations: int
    wall_s: float
    setup: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def bracket(self) -> tuple[float | None, float | None]:
        """``(found, bound)``: the true worst case lies between them."""
        return self.found, self.bound

    @property
    def resimulation_rel_diff(self) -> float | None:
        """Relative difference between the CVODES and fixed-step values of the worst signal."""
        re = self.extra.get("resimulation")
        return _float(re.get("rel_diff")) if isinstance(re, dict) else None

    def to_dict(self) -> dict[str, Any]:
        """The ``worstcase`` document (what ``workbench worstcase --json`` prints)."""
        values = {name: getattr(self, name) for name in TYPED} | self.extra
        out = {k: values[k] for k in ORDER if k in values}
        return out | {k: v for k, v in values.items() if k not in out}

    @classmethod
    def from_result(cls, result: Result) -> WorstCase:
        """The record of a ``worstcase`` :class:`~workbench.results.record.Result`, with its
        arrays."""
        return replace(cls.from_dict(result.data), arrays=dict(result.arrays))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> WorstCase:
        """Read a ``worstcase`` document (``ValueError`` when a contract key is missing)."""
        missing = [k for k in TYPED if k not in data]
        if missing:
            raise ValueError(f"a worst case needs the keys {', '.join(missing)}")
        details = data["bound_details"]
        return cls(
            controller=str(data["controller"]),
            objective=str(data["objective"]),
            plant=str(data["plant"]),
            dbar=float(data["dbar"]),
            horizon_s=float(data["horizon_s"]),
            found=_float(data["found"]),
            bound=_float(data["bound"]),
            fraction_of_bound=_float(data["fraction_of_bound"]),
            bound_details=dict(details) if isinstance(details, dict) else None,
            method=str(data["method"]),
            simulations=int(data["simulations"]),
            wall_s=float(data["wall_s"]),
            setup=dict(data["setup"] or {}),
            extra={k: v for k, v in data.items() if k not in TYPED and k != "provenance"},
        )

    def _repr_html_(self) -> str:
        share = self.fraction_of_bound
        details = self.bound_details or {}
        return html_table(
            [
                ("controller", self.controller),
                ("objective", self.objective),
                ("plant", self.plant),
                ("dbar (V)", self.dbar),
                ("horizon (s)", self.horizon_s),
                ("found", self.found),
                ("bound", self.bound),
                ("found / bound", None if share is None else f"{100 * share:.3f} %"),
                ("bound method", details.get("method")),
                ("bound certified", details.get("certified")),
                ("search", f"{self.method}, {self.simulations} simulations, {self.wall_s:.2f} s"),
            ]
        )


def worst_case(
    study: Study,
    *,
    controller: str,
    objective: str = "peak",
    method: str = "ocp",
    budget: int | None = None,
    plant: str | None = None,
    dbar: float | None = None,
) -> WorstCase:
    """Search the worst bounded disturbance of one closed loop and bracket it.

    Parameters
    ----------
    study : Study
        Supplies ``worstcase`` (``dbar``, horizon, grid, budget) and the loop.
    controller : str
        One of :data:`workbench.control.loop.CONTROLLERS`.
    objective : {"peak", "energy", "final", "drift"}
        What the disturbance maximises.
    method : {"ocp", "global", "random"}
        The search.
    budget : int, optional
        Simulations allowed; default ``study.worstcase.budget``.
    plant : {"design", "truth"}, optional
        Default ``study.worstcase.plant``.
    dbar : float, optional
        Disturbance bound; default ``study.worstcase.dbar``.

    Returns
    -------
    WorstCase
        ``found`` (re-simulated by CVODES) below ``bound`` when the loop has one.

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.with_overrides(wb.load_study(), {"worstcase.horizon": 2.0})
    >>> wc = wb.worst_case(study, controller="fixed", budget=4)
    >>> found, bound = wc.bracket
    >>> bool(found <= bound), round(wc.fraction_of_bound, 3)
    (True, 1.0)
    """
    from workbench.worstcase.search.driver import search_worst_case

    result = search_worst_case(
        study=study,
        controller=controller,
        objective=objective,
        method=method,
        budget=budget,
        plant=plant,
        dbar=dbar,
    )
    return WorstCase.from_result(result)
