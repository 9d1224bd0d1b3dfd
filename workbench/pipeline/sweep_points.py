"""The points of a sweep: the grid spanned by ``--param``/``--values``, every point validated
(path, type, range) in the calling process before any work starts, so that bad input fails at
once with a one-line :class:`~workbench.errors.ParameterError`.
:mod:`workbench.pipeline.sweeps` runs them.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from workbench.errors import ParameterError, describe, did_you_mean
from workbench.runtime.limits import MAX_GRID_POINTS
from workbench.study.model import Study, with_overrides
from workbench.study.rules import numeric_paths

__all__ = ["check_noise", "coerce_value", "grid", "point_value"]


def coerce_value(study: Study, path: str, value: Any) -> float | int:
    """*value* converted to the type of the numeric study field at *path*.

    Parameters
    ----------
    study : Study
        The study whose field is swept.
    path : str
        Dotted field path, e.g. ``"smc.eta"`` or ``"scenarios.fig4.eta"``.
    value : Any
        A number; integral floats are accepted for integer fields (``beam.elements = 8.0``).

    Returns
    -------
    float or int
        The value, as an ``int`` for integer fields. Raises :class:`ParameterError` for an
        unknown path (with a did-you-mean), a non-numeric field or a value of the wrong type.
    """
    current: Any = study.model_dump(mode="python")
    for key in path.split("."):
        if not isinstance(current, dict) or key not in current:
            with_overrides(study, {path: 0.0})  # raises the did-you-mean error
        current = current[key]
    if isinstance(current, bool) or not (current is None or isinstance(current, int | float)):
        kind = "a whole section" if isinstance(current, dict) else f"a {type(current).__name__}"
        raise ParameterError(
            f"param must name a numeric field of the study, got {path!r} ({kind})"
            + did_you_mean(path, numeric_paths(study))
        )
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"values of {path} must be numbers, got {describe(value)}")
    if not math.isfinite(float(value)):
        raise ParameterError(f"values of {path} must be finite numbers, got {value!r}")
    if isinstance(current, int):
        if float(value) != int(value):
            raise ParameterError(f"values of {path} must be integers, got {value!r}")
        return int(value)
    return float(value)


def grid(study: Study, param: list[str], values: list[list[float]]) -> list[dict[str, Any]]:
    """Every grid point as an overrides dict, in grid order, each one validated.

    Parameters
    ----------
    study : Study
        The base study.
    param : list of str
        Dotted field paths, one per axis.
    values : list of list of float
        The values of each axis, paired with *param* by position.

    Returns
    -------
    list of dict
        ``{path: value}`` per point; the first axis varies slowest. Raises
        :class:`ParameterError` for mismatched counts, repeated or unknown paths, wrong types or
        out-of-range values.
    """
    if len(param) != len(values):
        raise ParameterError(
            f"each --param must be followed by one --values, got {len(param)} --param and "
            f"{len(values)} --values"
        )
    if len(set(param)) != len(param):
        raise ParameterError(f"--param must not repeat a path, got {param}")
    axes: list[list[Any]] = []
    for path, vals in zip(param, values, strict=True):
        if len(vals) == 0:
            raise ParameterError(f"--values for {path} must list at least one number, got none")
        axes.append([coerce_value(study, path, v) for v in vals])
    size = math.prod(len(axis) for axis in axes)
    if size > MAX_GRID_POINTS:
        raise ParameterError(
            f"--values must give at most {MAX_GRID_POINTS} grid points, got "
            f"{' x '.join(str(len(axis)) for axis in axes)} = {size}"
        )
    points = [dict(zip(param, combo, strict=True)) for combo in itertools.product(*axes)]
    for point in points:
        with_overrides(study, point)  # range and cross-field checks, before any work
    return points


def point_value(study: Study, point: dict[str, Any], path: str) -> Any:
    """The value of *path* at a grid point: its override, else the study's own."""
    if path in point:
        return point[path]
    node: Any = study
    for key in path.split("."):
        node = node[key] if isinstance(node, dict) else getattr(node, key)
    return node


def check_noise(study: Study, scenario: str) -> None:
    """Refuse a Monte Carlo run (``--seeds``) of a scenario without a noise table."""
    if study.scenario(scenario).noise is None:
        noisy = ", ".join(sorted(n for n, s in study.scenarios.items() if s.noise is not None))
        raise ParameterError(
            f"--seeds needs a scenario with noise, got {scenario!r} (it has no noise table); "
            f"scenarios with noise: {noisy}"
        )
